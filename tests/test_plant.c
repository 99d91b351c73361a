/* The powertrain plant (host_sim/sim/plant.h). Each check has an oracle the plant does not share:
 * the energy balance (an invariant of any consistent model), the resistance torque of (16)
 * written out here, the current loop's designed frequency response (a formula of the PI
 * design), the double reference's closed forms (H2, written from EQUATIONS.md) with the
 * friction difference derived by hand, a brute-force MTPA search, and the cycle itself.
 * The runs are short and at 10 kHz so that the ASan build stays quick. */
#include "check.h"
#include "cycle.h"
#include "grade.h"
#include "params.h"
#include "plant.h"
#include "reference.h"
#include "testutil.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define PI_D 3.14159265358979323846

static plant_t pl;   /* large; static keeps it off the (ASan-enlarged) stack */

static void test_params(params_t *p)
{
    params_defaults(p);
    p->sensing_pwm_hz = 10000.0;   /* half the samples of the paper's 20 kHz, same loops */
}

static int init(const params_t *p)
{
    char err[256];
    if (plant_init(&pl, p, err, sizeof err) != 0) {
        check_fail(__FILE__, __LINE__, "plant_init: %s", err);
        return -1;
    }
    return 0;
}

/* (16), the plant's (docs/paper.md), with the rolling term on the normal force, for mass m at speed v on angle phi. */
static double resistance(const params_t *p, double m, double phi, double v)
{
    return m * p->vehicle_gravity_m_s2 * (sin(phi) + p->vehicle_rolling_resistance * cos(phi)) +
           0.5 * p->vehicle_drag_coefficient * p->vehicle_air_density_kg_m3 *
               p->vehicle_frontal_area_m2 * v * v;
}

/* A 30 s drive at 1 Hz: a start at 1.5 m/s^2 to 13.5 m/s, a short cruise, braking at
 * 1.2 m/s^2 to a stop, a few seconds at rest. */
static int short_cycle(cycle_t *c)
{
    static const double v[] = { 0, 0, 0, 1.5, 3, 4.5, 6, 7.5, 9, 10.5, 12, 13, 13.5, 13.5, 13.5,
                                13.5, 12.3, 11.1, 9.9, 8.7, 7.5, 6.3, 5.1, 3.9, 2.7, 1.5, 0.5, 0,
                                0, 0, 0 };
    double t[sizeof v / sizeof v[0]];
    char err[256];
    size_t i, n = sizeof v / sizeof v[0];
    for (i = 0; i < n; i++) {
        t[i] = (double)i;
    }
    if (cycle_from_samples(c, t, v, n, err, sizeof err) != 0) {
        check_fail(__FILE__, __LINE__, "cycle: %s", err);
        return -1;
    }
    return 0;
}

static double charge_out_as;   /* integral of the battery current over the last drive() */

/* Drive the cycle; returns the largest |vx - v_cmd| and the lowest vx seen. */
static double drive(const cycle_t *c, double *vx_min)
{
    obs_sample_t s;
    plant_truth_t tr;
    double t, t_end = cycle_end_s(c), worst = 0.0;
    uint64_t k, n = (uint64_t)(t_end / pl.ts_s);
    *vx_min = 0.0;
    charge_out_as = 0.0;
    for (k = 0; k < n; k++) {
        double v, a;
        t = (double)k * pl.ts_s;
        cycle_eval(c, t, &v, &a);
        plant_step(&pl, v, a, &s, &tr);
        worst = fmax(worst, fabs(tr.sig.vx - v));
        *vx_min = fmin(*vx_min, tr.sig.vx);
        charge_out_as += tr.ibat_a * pl.ts_s;
    }
    return worst;
}

static void check_energy(const char *what)
{
    const plant_energy_t *e = &pl.e;
    double res = plant_energy_residual_j(&pl);
    /* The target is 1 %. A consistent model with trapezoid accounts of RK4 states does
     * far better (1e-10 to 3e-6 here), so 2e-5 is asked: that still sees an
     * error of a tenth of a per cent in any one term (a torque, a loss). */
    if (!(fabs(res) <= 2e-5 * fabs(e->battery)) || !(e->battery > 0.0)) {
        check_fail(__FILE__, __LINE__, "%s: energy residual %.6g J of %.6g J from the cells", what,
                   res, e->battery);
    }
}

TEST(plant_energy_balance_paper_params)
{
    params_t p;
    cycle_t c;
    double vmin;
    test_params(&p);
    if (init(&p) != 0 || short_cycle(&c) != 0) {
        return;
    }
    CHECK(drive(&c, &vmin) < 0.894);   /* within 2 mph */
    CHECK(vmin >= 0.0);
    check_energy("paper params");
    CHECK(pl.e.rolling > 0.0 && pl.e.air > 0.0 && pl.e.copper > 0.0 && pl.e.friction > 0.0);
    /* coulomb counting: the SOC falls by the charge the battery current carried out */
    CHECK_NEAR(p.battery_soc_init - pl.soc, charge_out_as / (3600.0 * p.battery_capacity_ah), 1e-9);
    CHECK(charge_out_as > 0.0);
    cycle_free(&c);
}

/* Every loss path on at once: grade, gearbox efficiency, wheel and axle inertia, dead time,
 * sensor noise, offset and delay, an auxiliary load, a lossier boost. */
TEST(plant_energy_balance_every_loss)
{
    params_t p;
    cycle_t c;
    double vmin, worst;
    test_params(&p);
    p.vehicle_road_angle_rad = 0.03;
    p.vehicle_efficiency = 0.95;
    p.vehicle_wheel_inertia_kgm2 = 1.0;
    p.vehicle_axle_inertia_kgm2 = 0.2;
    p.plant_dead_time_s = 2e-6;
    p.plant_current_noise_a = 1.0;
    p.plant_current_offset_a = 0.5;
    p.plant_angle_delay_s = 20e-6;
    p.plant_aux_power_w = 500.0;
    p.plant_boost_efficiency = 0.95;
    p.plant_three_phase = 1.0;
    if (init(&p) != 0 || short_cycle(&c) != 0) {
        return;
    }
    worst = drive(&c, &vmin);
    CHECK(worst < 0.894);
    CHECK(vmin >= 0.0);
    check_energy("every loss");
    CHECK(pl.e.gear > 0.0 && pl.e.grade > 0.0 && pl.e.boost > 0.0 && pl.e.aux > 0.0);
    cycle_free(&c);
}

/* Constant-speed cruise: the motor supplies the resistances of (16) through the gear, plus
 * its own viscous friction. Written out here from the params. With a payload, the TRUE mass
 * m + payload; with grade_pct (!= 0) the road is a grade profile of that constant grade on top
 * of vehicle.road_angle_rad. */
static void cruise(double phi, double eta, double v0, double payload_kg, double grade_pct)
{
    params_t p;
    cycle_t c;
    obs_sample_t s;
    plant_truth_t tr;
    double t[2] = { 0.0, 4.0 }, v[2], g, rw, wm, f_res, want, sum = 0.0, vx_err = 0.0, m;
    const double gx = 0.0;
    char err[256];
    uint64_t k, n, n_avg = 0;
    test_params(&p);
    p.vehicle_road_angle_rad = phi;
    p.vehicle_efficiency = eta;
    p.load_payload_kg = payload_kg;
    m = p.vehicle_mass_kg + payload_kg;
    v[0] = v[1] = v0;
    if (init(&p) != 0 || cycle_from_samples(&c, t, v, 2, err, sizeof err) != 0) {
        return;
    }
    if (grade_pct != 0.0) {
        CHECK_EQ_INT(plant_set_grade(&pl, &gx, &grade_pct, 1, err, sizeof err), 0);
        phi += atan(grade_pct / 100.0);
    }
    g = p.vehicle_gear_ratio;
    rw = p.vehicle_wheel_radius_m;
    wm = v0 * g / rw;
    pl.wm_radps = wm;   /* already rolling */
    pl.stuck = 0;
    f_res = resistance(&p, m, phi, v0);
    want = f_res * rw / (g * eta) + p.motor_viscous_friction_nms * wm;
    n = (uint64_t)(4.0 * p.sensing_pwm_hz);
    for (k = 0; k < n; k++) {
        plant_step(&pl, v0, 0.0, &s, &tr);
        if (k >= n / 2) {
            sum += tr.sig.tm;
            n_avg++;
            vx_err = fmax(vx_err, fabs(tr.sig.vx - v0));
        }
    }
    CHECK_NEAR(sum / (double)n_avg, want, 1e-3 * want + 0.02);
    CHECK(vx_err < 0.005);
    CHECK_NEAR(tr.mass_kg, m, 1e-9);
    CHECK_NEAR(tr.grade_rad, phi, 1e-12);
    /* the axle loads carry m g cos(phi) */
    CHECK_NEAR(tr.sig.fzf + tr.sig.fzr, m * p.vehicle_gravity_m_s2 * cos(phi), 1e-6);
    CHECK_NEAR(tr.distance_m, v0 * (double)n * pl.ts_s, 0.05);
    CHECK_EQ_INT(tr.brake, 0);   /* cruising or climbing: no pedal */
    cycle_free(&c);
}

TEST(plant_cruise_torque_is_resistance_torque)
{
    cruise(0.0, 1.0, 20.0, 0.0, 0.0);
    cruise(0.0, 1.0, 8.0, 0.0, 0.0);
    cruise(0.04, 0.93, 15.0, 0.0, 0.0);
}

/* The current loop: PI zero on the winding's pole, crossover wc; with the loop's 1.5 periods of
 * delay (one of computation, half of the zero-order hold) the closed loop is
 * T(jw) = L / (1 + L), L = (wc / jw) exp(-jw 1.5 Ts). The rotor is held at speed (a
 * dynamometer) so that the decoupling is in play. */
static double loop_gain_model(double w, double wc, double ts)
{
    double re = -(wc / w) * sin(w * 1.5 * ts), im = -(wc / w) * cos(w * 1.5 * ts);
    return sqrt(re * re + im * im) / sqrt((1.0 + re) * (1.0 + re) + im * im);
}

static double sine_gain(const params_t *p, double f_hz, int d_axis)
{
    obs_sample_t s;
    double w = 2.0 * PI_D * f_hz, sc = 0.0, ss = 0.0;
    uint64_t k, n = (uint64_t)(0.2 * p->sensing_pwm_hz), n0 = n / 2;
    if (init(p) != 0) {
        return 0.0;
    }
    pl.mode = PLANT_CURRENT;
    pl.lock_speed = 1;
    pl.wm_radps = 300.0;
    pl.stuck = 0;
    for (k = 0; k < n; k++) {
        double r = 20.0 * sin(w * pl.ts_s * (double)k);
        pl.iq_ref_a = 100.0 + (d_axis ? 0.0 : r);
        pl.id_ref_a = -50.0 + (d_axis ? r : 0.0);
        plant_step(&pl, 0.0, 0.0, &s, NULL);
        if (k >= n0) {
            double t = pl.ts_s * (double)(k + 1), y = d_axis ? pl.id_a + 50.0 : pl.iq_a - 100.0;
            sc += y * cos(w * t);
            ss += y * sin(w * t);
        }
    }
    return 2.0 * sqrt(sc * sc + ss * ss) / (double)(n - n0) / 20.0;
}

TEST(plant_current_loop_bandwidth)
{
    params_t p;
    obs_sample_t s;
    double fc, wc, peak = 0.0, t63 = -1.0, id_max = 0.0, step = 30.0, g1, g2;
    uint64_t k;
    int axis;
    params_defaults(&p);   /* 20 kHz: the loop as designed for the paper's controller */
    fc = p.plant_current_bw_hz;
    wc = 2.0 * PI_D * fc;
    for (axis = 0; axis < 2; axis++) {
        g1 = sine_gain(&p, fc, axis);
        CHECK_NEAR(g1, loop_gain_model(wc, wc, 1.0 / p.sensing_pwm_hz), 0.02);
        g2 = sine_gain(&p, 2.0 * fc, axis);
        CHECK_NEAR(g2, loop_gain_model(2.0 * wc, wc, 1.0 / p.sensing_pwm_hz), 0.02);
        g2 = sine_gain(&p, 0.25 * fc, axis);
        CHECK_NEAR(g2, loop_gain_model(0.25 * wc, wc, 1.0 / p.sensing_pwm_hz), 0.01);
        CHECK(g1 > 1.0 / sqrt(2.0));   /* -3 dB lies above the designed bandwidth */
    }

    /* step inside the linear range of the inverter */
    if (init(&p) != 0) {
        return;
    }
    pl.mode = PLANT_CURRENT;
    pl.lock_speed = 1;
    pl.wm_radps = 300.0;
    pl.stuck = 0;
    pl.iq_ref_a = 100.0;
    for (k = 0; k < 4000; k++) {
        plant_step(&pl, 0.0, 0.0, &s, NULL);
    }
    pl.iq_ref_a = 100.0 + step;
    for (k = 0; k < 400; k++) {
        double di;
        plant_step(&pl, 0.0, 0.0, &s, NULL);
        di = pl.iq_a - 100.0;
        peak = fmax(peak, di);
        id_max = fmax(id_max, fabs(pl.id_a));
        if (t63 < 0.0 && di >= 0.632 * step) {
            t63 = pl.ts_s * (double)(k + 1);
        }
    }
    CHECK(t63 > 0.0 && t63 <= 1.0 / wc + 2.0 * pl.ts_s);   /* first order in 1/wc, plus the delay */
    CHECK(peak < 1.1 * step);
    CHECK_NEAR(pl.iq_a, 100.0 + step, 1.0);
    /* the decoupling keeps the d axis out of it, but for the loop delay: the q step's
     * back-EMF change wLq diq goes uncompensated for 1.5 periods */
    CHECK(id_max < 0.15 * step);
    CHECK(fabs(pl.id_a) < 1.0);
}

/* The plant's mechanics against the closed forms, fed the same id, iq, wm. Without friction
 * they are the same physics written twice; Bm makes every output the closed form at the torque
 * Tm - Bm wm, so Fx differs by -(G/Rw) (1 - Jtotal G / (Rw^2 M)) Bm wm. */
TEST(plant_mechanics_match_closed_forms)
{
    static const double iqs[] = { -300.0, -50.0, 0.0, 80.0, 400.0 }, ids[] = { 0.0, -150.0 };
    static const double wms[] = { 1.0, 150.0, 600.0 };
    params_t p;
    est_t a, b;
    size_t i, j, k;
    double m_eff, k1;
    params_defaults(&p);
    p.motor_viscous_friction_nms = 0.0;
    p.vehicle_axle_inertia_kgm2 = 0.3;   /* Jas enters Tas; with Jw = 0 the two agree */
    if (init(&p) != 0) {
        return;
    }
    for (i = 0; i < 5; i++) {
        for (j = 0; j < 2; j++) {
            for (k = 0; k < 3; k++) {
                plant_mechanics(&pl, ids[j], iqs[i], wms[k], 0, &a);
                ref_closed_forms(&p, ids[j], iqs[i], wms[k], &b);
                CHECK_NEAR(a.tm, b.tm, 1e-9 * fabs(b.tm) + 1e-9);
                CHECK_NEAR(a.dwm, b.dwm, 1e-9 * fabs(b.dwm) + 1e-9);
                CHECK_NEAR(a.tas, b.tas, 1e-9 * fabs(b.tas) + 1e-9);
                CHECK_NEAR(a.tw, b.tw, 1e-9 * fabs(b.tw) + 1e-9);
                CHECK_NEAR(a.fx, b.fx, 1e-9 * fabs(b.fx) + 1e-9);
                CHECK_NEAR(a.fzf, b.fzf, 1e-9 * fabs(b.fzf));
                CHECK_NEAR(a.fzr, b.fzr, 1e-9 * fabs(b.fzr));
                CHECK_NEAR(a.ax, b.ax, 1e-9 * fabs(b.ax) + 1e-12);
            }
        }
    }

    params_defaults(&p);   /* with the paper's Bm */
    if (init(&p) != 0) {
        return;
    }
    m_eff = p.vehicle_mass_kg + p.vehicle_inertia_total_kgm2 * p.vehicle_gear_ratio /
                                    (p.vehicle_wheel_radius_m * p.vehicle_wheel_radius_m);
    k1 = p.vehicle_gear_ratio / p.vehicle_wheel_radius_m *
         (1.0 - p.vehicle_inertia_total_kgm2 * p.vehicle_gear_ratio /
                    (p.vehicle_wheel_radius_m * p.vehicle_wheel_radius_m * m_eff));
    for (k = 0; k < 3; k++) {
        double bw = p.motor_viscous_friction_nms * wms[k];
        plant_mechanics(&pl, -50.0, 250.0, wms[k], 0, &a);
        ref_closed_forms(&p, -50.0, 250.0, wms[k], &b);
        CHECK_NEAR(a.fx - b.fx, -k1 * bw, 1e-9 * fabs(b.fx));
        CHECK_NEAR(a.fzf - b.fzf, p.vehicle_cg_height_m * k1 * bw /
                   (p.vehicle_cg_to_front_axle_m + p.vehicle_cg_to_rear_axle_m), 1e-9 * fabs(b.fzf));
        CHECK_NEAR((a.ax - b.ax) * m_eff, -bw * p.vehicle_gear_ratio / p.vehicle_wheel_radius_m, 1e-9);
    }

    /* a wheel inertia: the plant's rotating inertia is sized from the paper's delta-m, so the
     * acceleration still agrees (Fx does not: docs/paper.md "Inertia") */
    params_defaults(&p);
    p.motor_viscous_friction_nms = 0.0;
    p.vehicle_wheel_inertia_kgm2 = 2.0;
    if (init(&p) != 0) {
        return;
    }
    plant_mechanics(&pl, 0.0, 200.0, 300.0, 0, &a);
    ref_closed_forms(&p, 0.0, 200.0, 300.0, &b);
    CHECK_NEAR(a.ax, b.ax, 1e-9 * fabs(b.ax));
    CHECK_NEAR(a.fzf + a.fzr, p.vehicle_mass_kg * p.vehicle_gravity_m_s2, 1e-9 * a.fzf);

    /* Newton for the car body, whatever the driveline: Fx = m ax + resistances; and the two
     * wheel-side inertias take Jas dww and Jw dww out of the torque */
    params_defaults(&p);
    p.vehicle_wheel_inertia_kgm2 = 2.0;
    p.vehicle_axle_inertia_kgm2 = 0.5;
    p.vehicle_efficiency = 0.9;
    p.vehicle_road_angle_rad = 0.05;
    if (init(&p) != 0) {
        return;
    }
    for (i = 0; i < 5; i++) {
        for (k = 0; k < 3; k++) {
            double v, f_res;
            plant_mechanics(&pl, -30.0, iqs[i], wms[k], 0, &a);
            v = a.vx;
            f_res = resistance(&p, p.vehicle_mass_kg, p.vehicle_road_angle_rad, v);
            CHECK_NEAR(a.fx, p.vehicle_mass_kg * a.ax + f_res, 1e-9 * (fabs(a.fx) + f_res));
            CHECK_NEAR(a.tw - a.fx * p.vehicle_wheel_radius_m, 2.0 * a.dwm / p.vehicle_gear_ratio, 1e-9 * fabs(a.tw) + 1e-9);
            CHECK_NEAR(a.tas - a.tw, 0.5 * a.dwm / p.vehicle_gear_ratio, 1e-9 * fabs(a.tas) + 1e-9);
            CHECK_NEAR(a.ax, a.dwm * p.vehicle_wheel_radius_m / p.vehicle_gear_ratio, 1e-12);
        }
    }
}

/* MTPA: at a given current amplitude no current angle gives more torque (brute force over the
 * angle, torque (6) written here). */
TEST(plant_mtpa_is_max_torque_per_amp)
{
    params_t p;
    double is = 300.0, best = 0.0, best_beta = 0.0, beta, id, iq, t_mtpa, kt;
    params_defaults(&p);
    if (init(&p) != 0) {
        return;
    }
    kt = 0.75 * p.motor_poles;
    for (beta = 0.0; beta < PI_D / 2.0; beta += 1e-5) {
        double t;
        id = -is * sin(beta);
        iq = is * cos(beta);
        t = kt * iq * (p.motor_flux_wb + (p.motor_ld_h - p.motor_lq_h) * id);
        if (t > best) {
            best = t;
            best_beta = beta;
        }
    }
    t_mtpa = plant_mtpa_torque(&pl, is);
    CHECK_NEAR(t_mtpa, best, 1e-6 * best);
    /* the reference for that torque at low speed is that current vector */
    (void)plant_current_ref(&pl, t_mtpa, 50.0, &id, &iq);
    (void)plant_current_ref(&pl, t_mtpa, 50.0, &id, &iq);   /* Newton warm start converged */
    CHECK_NEAR(sqrt(id * id + iq * iq), is, 0.01);
    CHECK_NEAR(atan2(-id, iq), best_beta, 1e-3);
    /* braking: the mirror image in iq */
    (void)plant_current_ref(&pl, -t_mtpa, 50.0, &id, &iq);
    CHECK_NEAR(iq, -is * cos(best_beta), 0.05);
}

/* Flux weakening: at high speed the reference keeps the steady-state voltage inside the
 * margin of Vdc / sqrt(3) and still gives the torque when it can. */
TEST(plant_flux_weakening_within_voltage_limit)
{
    params_t p;
    double id, iq, wm = 900.0, we, vd, vq, vlim, t;
    unsigned f;
    params_defaults(&p);
    if (init(&p) != 0) {
        return;
    }
    we = 0.5 * p.motor_poles * wm;
    vlim = p.plant_voltage_margin * p.plant_dc_link_v / sqrt(3.0);
    f = plant_current_ref(&pl, 150.0, wm, &id, &iq);
    CHECK(f & PLANT_F_FIELD_WEAK);
    CHECK(id < 0.0);
    vd = p.motor_rs_ohm * id - we * p.motor_lq_h * iq;
    vq = p.motor_rs_ohm * iq + we * (p.motor_ld_h * id + p.motor_flux_wb);
    CHECK(sqrt(vd * vd + vq * vq) <= 1.01 * vlim);   /* Rs is neglected in the ellipse: 1 % */
    t = 0.75 * p.motor_poles * iq * (p.motor_flux_wb + (p.motor_ld_h - p.motor_lq_h) * id);
    CHECK_NEAR(t, 150.0, 1.5);
    CHECK(sqrt(id * id + iq * iq) <= p.plant_current_max_a + 1e-9);
    /* below base speed no weakening */
    f = plant_current_ref(&pl, 100.0, 100.0, &id, &iq);
    CHECK((f & PLANT_F_FIELD_WEAK) == 0);
}

/* At rest: below the static threshold the car does not move; above it, it moves forwards; on a
 * grade with the driver stopped the brake holds it. */
TEST(plant_standstill_rule)
{
    params_t p;
    obs_sample_t s;
    plant_truth_t tr;
    double hold_n, tm_hold;
    uint64_t k;
    test_params(&p);
    if (init(&p) != 0) {
        return;
    }
    hold_n = p.vehicle_rolling_resistance * p.vehicle_mass_kg * p.vehicle_gravity_m_s2;
    tm_hold = hold_n * p.vehicle_wheel_radius_m / p.vehicle_gear_ratio;
    pl.mode = PLANT_TORQUE;
    pl.tm_cmd_nm = 0.9 * tm_hold;
    for (k = 0; k < 5000; k++) {
        plant_step(&pl, 0.0, 0.0, &s, &tr);
    }
    CHECK(pl.wm_radps == 0.0 && (tr.sig.flags & PLANT_F_STUCK));
    CHECK(tr.sig.ax == 0.0);
    pl.tm_cmd_nm = 1.2 * tm_hold;
    for (k = 0; k < 5000; k++) {
        plant_step(&pl, 0.0, 0.0, &s, &tr);
    }
    CHECK(pl.wm_radps > 0.0 && !(tr.sig.flags & PLANT_F_STUCK));
    /* backwards torque from rest: held (hill-hold), never rolls back */
    if (init(&p) != 0) {
        return;
    }
    pl.mode = PLANT_TORQUE;
    pl.tm_cmd_nm = -5.0 * tm_hold;
    for (k = 0; k < 5000; k++) {
        plant_step(&pl, 0.0, 0.0, &s, &tr);
    }
    CHECK(pl.wm_radps == 0.0);

    p.vehicle_road_angle_rad = -0.05;   /* downhill it would roll: the driver's brake holds */
    if (init(&p) != 0) {
        return;
    }
    for (k = 0; k < 5000; k++) {
        plant_step(&pl, 0.0, 0.0, &s, &tr);
    }
    CHECK(pl.wm_radps == 0.0 && pl.hold);
}

/* --- a real drive (docs/paper.md "A real drive"): payload, grade profile, friction brakes with
 * the brake-light switch, tyre slip. Against hand-derived numbers (the climb's force, the
 * blending split, the slip curve's slope) or invariants (the energy balance with brake and
 * slip losses, friction bounding the acceleration). */

static int make_cycle(cycle_t *c, const double *t, const double *v, size_t n)
{
    char err[256];
    if (cycle_from_samples(c, t, v, n, err, sizeof err) != 0) {
        check_fail(__FILE__, __LINE__, "cycle: %s", err);
        return -1;
    }
    return 0;
}

/* --- payload and grade --------------------------------------------------------------------- */

/* A steady climb of a 5 % grade, 15 % heavier than the params say: the motor supplies
 * m g (sin phi + mu cos phi) + kair v^2 at the wheels with the TRUE mass, plus Bm wm. */
TEST(plant_payload_climb_needs_true_mass_and_grade)
{
    params_t p;
    char err[256];
    test_params(&p);
    cruise(0.0, 1.0, 15.0, 0.15 * p.vehicle_mass_kg, 5.0);
    cruise(0.01, 0.95, 10.0, -300.0, 3.0);   /* lighter than the params, on a slope and a grade */
    p.load_payload_kg = -p.vehicle_mass_kg;
    CHECK(plant_init(&pl, &p, err, sizeof err) != 0 && strstr(err, "load.payload_kg") != NULL);
}

TEST(plant_grade_profile_interpolates_and_repeats)
{
    static const double gx[3] = { 0.0, 100.0, 200.0 }, gp[3] = { 0.0, 4.0, -2.0 };
    params_t p;
    char err[256];
    test_params(&p);
    p.vehicle_road_angle_rad = 0.01;   /* the profile adds to it */
    if (init(&p) != 0) {
        return;
    }
    CHECK_NEAR(plant_grade_rad(&pl, 50.0), 0.01, 0.0);   /* flat until a profile is given */
    CHECK_EQ_INT(plant_set_grade(&pl, gx, gp, 3, err, sizeof err), 0);
    CHECK_NEAR(plant_grade_rad(&pl, 50.0), 0.01 + atan(0.02), 1e-15);
    CHECK_NEAR(plant_grade_rad(&pl, 150.0), 0.01 + atan(0.01), 1e-15);
    CHECK_NEAR(plant_grade_rad(&pl, 100.0), 0.01 + atan(0.04), 1e-15);
    CHECK_NEAR(plant_grade_rad(&pl, -10.0), 0.01, 1e-15);                 /* held beyond the ends */
    CHECK_NEAR(plant_grade_rad(&pl, 900.0), 0.01 + atan(-0.02), 1e-15);

    /* the built-in hills: a flat start, +amplitude from 5/32 to 9/32 of the period, repeating */
    test_params(&p);
    p.road_grade_amplitude_pct = 5.0;
    p.road_grade_period_m = 3200.0;
    if (init(&p) != 0) {
        return;
    }
    CHECK_NEAR(plant_grade_rad(&pl, 100.0), 0.0, 0.0);
    CHECK_NEAR(plant_grade_rad(&pl, 700.0), atan(0.05), 1e-15);
    CHECK_NEAR(plant_grade_rad(&pl, 3 * 3200.0 + 700.0), atan(0.05), 1e-12);
    CHECK_NEAR(plant_grade_rad(&pl, 1600.0), atan(-0.05), 1e-12);
    CHECK_EQ_INT(plant_set_grade(&pl, gx, gp, 3, err, sizeof err), -1);   /* one profile only */
    CHECK(strstr(err, "road.grade_amplitude_pct") != NULL);
}

static void expect_grade_error(const char *text, const char *want_after_path)
{
    char err[1024], want[1024];
    const char *path = test_tmp_path("grade.csv");
    grade_t g;
    test_write_text(path, text);
    snprintf(want, sizeof want, "%s:%s", path, want_after_path);
    if (grade_load(path, &g, err, sizeof err) == 0) {
        check_fail(__FILE__, __LINE__, "loaded, want \"%s\"", want);
        grade_free(&g);
    } else if (strstr(err, want) == NULL) {
        check_fail(__FILE__, __LINE__, "got \"%s\", want \"%s\"", err, want);
    }
    CHECK(g.n == 0 && g.x_m == NULL);
}

TEST(grade_file_reads_and_names_bad_lines)
{
    char err[1024];
    const char *path = test_tmp_path("grade.csv");
    grade_t g;
    test_write_text(path, "# hills\ndistance_m,grade_pct\n0,0\n\n150.5, -3.5\r\n# c\n400,2\n");
    CHECK_EQ_INT(grade_load(path, &g, err, sizeof err), 0);
    CHECK_EQ_INT(g.n, 3);
    if (g.n == 3) {
        CHECK_NEAR(g.x_m[1], 150.5, 0.0);
        CHECK_NEAR(g.pct[1], -3.5, 0.0);
        CHECK_NEAR(g.x_m[2], 400.0, 0.0);
    }
    grade_free(&g);
    expect_grade_error("distance,grade\n0,0\n", "1: header: 'distance,grade', want 'distance_m,grade_pct'");
    expect_grade_error("distance_m,grade_pct\n0,0\n10,x\n", "3: grade_pct: 'x' is not a number");
    expect_grade_error("distance_m,grade_pct\n0,0\n,1\n", "3: distance_m: '' is not a number");
    expect_grade_error("distance_m,grade_pct\n0,inf\n", "2: grade_pct: 'inf' is not a finite number");
    expect_grade_error("distance_m,grade_pct\n0,0\n10,1\n10,2\n", "4: distance_m: 10 is not after the previous row's 10");
    expect_grade_error("distance_m,grade_pct\n0,0\n10,150\n", "3: grade_pct: 150 is outside -100..100");
    expect_grade_error("distance_m,grade_pct\n0,0,1\n", "2: row: want 2 fields (distance_m,grade_pct)");
    expect_grade_error("distance_m,grade_pct\n5\n", "2: row: want 2 fields");
    expect_grade_error("# nothing\ndistance_m,grade_pct\n", "0: file: no rows");
    (void)remove(path);
    CHECK(grade_load(path, &g, err, sizeof err) != 0 && strstr(err, ":0: file: cannot open") != NULL);
}

/* --- friction brakes and the switch -------------------------------------------------------- */

/* Braking at up to 3.3 m/s^2 from 20 m/s with regeneration limited to 1.5 m/s^2 (force
 * m 1.5): the motor's command is exactly that limit, the friction brakes take the rest of the
 * driver's feed-forward demand -(m_eff a + F_res) (the PI only trims it); with a 20 kW power
 * limit the motor's part is 20 kW / v. */
static void brake_run(double regen_decel, double regen_power)
{
    static const double t[5] = { 0.0, 1.0, 2.0, 6.0, 7.0 };
    static const double v[5] = { 20.0, 20.0, 19.25, 7.25, 6.75 };   /* -3 m/s^2 from 2.25 s to 5.75 s */
    params_t p;
    cycle_t c;
    obs_sample_t s;
    plant_truth_t tr;
    double ratio, m, m_eff, dm, worst_split = 0.0, worst_fb = 0.0, fb_max = 0.0;
    uint64_t k, n, n_checked = 0;
    test_params(&p);
    p.brake_regen_decel_mps2 = regen_decel;
    p.brake_regen_power_w = regen_power;
    if (init(&p) != 0 || make_cycle(&c, t, v, 5) != 0) {
        return;
    }
    ratio = p.vehicle_wheel_radius_m / p.vehicle_gear_ratio;
    m = p.vehicle_mass_kg;
    dm = p.vehicle_inertia_total_kgm2 * p.vehicle_gear_ratio /
         (p.vehicle_wheel_radius_m * p.vehicle_wheel_radius_m);   /* Jw = 0 */
    m_eff = m + dm;
    pl.wm_radps = 20.0 / ratio;
    pl.stuck = 0;
    n = (uint64_t)(7.0 * p.sensing_pwm_hz);
    for (k = 0; k < n; k++) {
        double tt = (double)k * pl.ts_s, vc, ac;
        int due = plant_outer_due(&pl);
        cycle_eval(&c, tt, &vc, &ac);
        plant_step(&pl, vc, ac, &s, &tr);
        fb_max = fmax(fb_max, tr.fbrake_n);
        if (due && tt > 2.75 && tt < 5.5) {
            double vv = tr.sig.vx, lim = regen_decel > 0.0 ? m * regen_decel : 1e30;
            double want_fb, tm_want;
            if (regen_power > 0.0) {
                lim = fmin(lim, regen_power / vv);
            }
            /* the motor at the limit: torque from force through the gear, plus Bm wm */
            tm_want = -lim * ratio + p.motor_viscous_friction_nms * tr.sig.wm;
            want_fb = -(m_eff * ac + resistance(&p, m, 0.0, vc)) - lim;
            if (want_fb > 0.0) {
                worst_split = fmax(worst_split, fabs(tr.tm_cmd_nm - tm_want));
                worst_fb = fmax(worst_fb, fabs(tr.fbrake_n - want_fb));
            }
            CHECK_EQ_INT(tr.brake, 1);
            n_checked++;
        }
        if (tt < 0.9) {
            CHECK_EQ_INT(tr.brake, 0);   /* cruising: no pedal */
            CHECK_NEAR(tr.fbrake_n, 0.0, 0.0);
        }
    }
    CHECK(n_checked > 5000);
    if (!(worst_split < 1e-9) || !(worst_fb < 30.0)) {
        check_fail(__FILE__, __LINE__, "regen %g m/s^2, %g W: motor off its limit by %.3g N m, "
                   "friction off the demand by %.3g N", regen_decel, regen_power, worst_split, worst_fb);
    }
    CHECK(fb_max > 1000.0);
    CHECK(pl.e.brake > 0.0);
    cycle_free(&c);
}

TEST(plant_brake_blending_splits_at_the_regen_limit)
{
    brake_run(1.5, 0.0);
    brake_run(0.0, 20000.0);   /* power-limited: 1000 N at 20 m/s, 2759 N at 7.25 m/s */
}

/* Braking within the regenerative limit needs no friction; braking gentler than the
 * accelerator lifted gives (liftoff) leaves the switch off. */
TEST(plant_brake_switch_follows_the_pedal)
{
    static const double t[12] = { 0.0, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 9.0, 10.0, 11.0, 12.0, 13.0 };
    static const double v[12] = { 15.0, 15.0, 14.7, 14.4, 14.1, 13.8, 13.8, 12.8, 11.8, 10.8, 9.8, 9.8 };
    /* -0.3 m/s^2 from 2 to 6 s, -1.0 m/s^2 from 8 to 12 s (the spline's peaks: 0.45, 1.0) */
    params_t p;
    cycle_t c;
    obs_sample_t s;
    plant_truth_t tr;
    uint64_t k, n, on_gentle = 0, on_firm = 0, n_gentle = 0, n_firm = 0;
    double fb_max = 0.0;
    test_params(&p);
    p.brake_regen_decel_mps2 = 1.5;
    p.brake_liftoff_decel_mps2 = 0.5;
    if (init(&p) != 0 || make_cycle(&c, t, v, 12) != 0) {
        return;
    }
    pl.wm_radps = 15.0 * p.vehicle_gear_ratio / p.vehicle_wheel_radius_m;
    pl.stuck = 0;
    n = (uint64_t)(13.0 * p.sensing_pwm_hz);
    for (k = 0; k < n; k++) {
        double tt = (double)k * pl.ts_s, vc, ac;
        cycle_eval(&c, tt, &vc, &ac);
        plant_step(&pl, vc, ac, &s, &tr);
        fb_max = fmax(fb_max, tr.fbrake_n);   /* never beyond 1.5 m/s^2: no friction */
        if (tt > 3.0 && tt < 5.0) {
            n_gentle++;
            on_gentle += tr.brake != 0.0;
        } else if (tt > 9.0 && tt < 11.0) {
            n_firm++;
            on_firm += tr.brake != 0.0;
        }
    }
    CHECK_EQ_INT(on_gentle, 0);
    CHECK_EQ_INT(on_firm, n_firm);
    CHECK_NEAR(fb_max, 0.0, 0.0);
    CHECK(n_gentle > 0 && n_firm > 0);
    cycle_free(&c);
}

/* --- tyre slip ------------------------------------------------------------------------------ */

TEST(plant_tyre_curve_slope_is_the_stiffness)
{
    params_t p;
    double k = 1e-6;
    test_params(&p);
    p.tyre_slip_stiffness = 12.0;
    p.tyre_peak_mu = 0.9;
    p.tyre_patch_mu = 0.2;
    p.tyre_patch_start_m = 100.0;
    p.tyre_patch_length_m = 50.0;
    if (init(&p) != 0) {
        return;
    }
    CHECK_NEAR(plant_tyre_mu(&pl, k) / k, 12.0, 1e-6);                 /* C at small slip */
    CHECK_NEAR(plant_tyre_mu(&pl, -k), -plant_tyre_mu(&pl, k), 0.0);   /* odd */
    CHECK_NEAR(plant_tyre_mu(&pl, 1.0), 0.9 * tanh(12.0 / 0.9), 1e-15);
    CHECK(plant_tyre_mu(&pl, 1.0) < 0.9 && plant_tyre_mu(&pl, 1.0) > 0.899);   /* saturates */
    pl.x_m = 120.0;                                                     /* on the patch */
    CHECK_NEAR(plant_tyre_mu(&pl, k) / k, 12.0, 1e-6);
    CHECK(plant_tyre_mu(&pl, 1.0) <= 0.2 && plant_tyre_mu(&pl, 1.0) > 0.1999);
    pl.x_m = 150.0;                                                     /* past it */
    CHECK(plant_tyre_mu(&pl, 1.0) > 0.899);
}

/* A launch at 2 m/s^2 (1 s at rest, then up to 16 m/s, held to 25 s) on a slipping tyre;
 * returns the most the wheel's surface speed ran ahead of the car, relative to the car's speed
 * above 0.5 m/s, and fills the worst slip and ax. */
static double ice_ax_max;   /* the largest ax on the patch in the last launch() */

static double launch(const params_t *p, double *slip_max, double *ax_max, double *vx_end)
{
    static const double t[4] = { 0.0, 1.0, 9.0, 25.0 };
    static const double v[4] = { 0.0, 0.0, 16.0, 16.0 };
    cycle_t c;
    obs_sample_t s;
    plant_truth_t tr;
    double ahead = 0.0;
    uint64_t k, n;
    *slip_max = *ax_max = ice_ax_max = 0.0;
    if (init(p) != 0 || make_cycle(&c, t, v, 4) != 0) {
        return 0.0;
    }
    n = (uint64_t)(25.0 * p->sensing_pwm_hz);
    for (k = 0; k < n; k++) {
        double vc, ac;
        cycle_eval(&c, (double)k * pl.ts_s, &vc, &ac);
        plant_step(&pl, vc, ac, &s, &tr);
        if (tr.sig.vx > 0.5) {
            ahead = fmax(ahead, tr.sig.ww * p->vehicle_wheel_radius_m / tr.sig.vx - 1.0);
        }
        *slip_max = fmax(*slip_max, tr.slip);
        *ax_max = fmax(*ax_max, tr.sig.ax);
        if (pl.x_m < p->tyre_patch_start_m + p->tyre_patch_length_m) {
            ice_ax_max = fmax(ice_ax_max, tr.sig.ax);
        }
        CHECK(tr.sig.vx >= 0.0 && tr.sig.wm >= 0.0);
    }
    *vx_end = tr.sig.vx;
    cycle_free(&c);
    return ahead;
}

TEST(plant_low_mu_launch_spins_the_wheels)
{
    params_t p;
    double slip, ax, vx_end, ahead, mu_g;
    test_params(&p);
    p.tyre_slip_stiffness = 15.0;
    p.tyre_peak_mu = 1.0;
    /* dry road: the slip the 3 m/s^2 peak needs, mu = tanh(15 s) ~ 0.8 at s = 0.07 at most */
    ahead = launch(&p, &slip, &ax, &vx_end);
    CHECK(slip > 0.01 && slip < 0.07);
    CHECK(ahead < 0.07);
    CHECK_NEAR(vx_end, 16.0, 0.05);
    check_energy("dry launch with slip");
    CHECK(pl.e.slip > 0.0);
    /* ice for the first 10 m: the wheels spin ahead of the car until traction control holds
     * the slip near tcs_slip (0.15), and friction bounds the car's acceleration: ax <= mu g */
    p.tyre_patch_mu = 0.1;
    p.tyre_patch_start_m = 0.0;
    p.tyre_patch_length_m = 10.0;
    ahead = launch(&p, &slip, &ax, &vx_end);
    mu_g = 0.1 * p.vehicle_gravity_m_s2;
    CHECK(ahead > 0.1);
    CHECK(slip > 0.8 * p.tyre_tcs_slip && slip < 0.5);
    CHECK(ax > 0.0);
    check_energy("ice launch");
    /* off the patch it grips again: the car ends at the cycle's speed */
    CHECK_NEAR(vx_end, 16.0, 0.2);
    /* ... and on the patch ax <= mu g (the first 10 m at most 0.98 m/s^2) */
    CHECK(ice_ax_max <= mu_g);
}

/* A very stiff tyre on a dry road is the rigid driveline: no slip to speak of. */
TEST(plant_stiff_tyre_is_the_rigid_driveline)
{
    params_t p;
    double slip, ax, vx_end;
    test_params(&p);
    p.tyre_slip_stiffness = 100.0;
    (void)launch(&p, &slip, &ax, &vx_end);
    CHECK(slip < 0.012);   /* mu 0.8 at most: atanh(0.8) / 100 = 0.011 */
    check_energy("stiff tyre");
    CHECK_NEAR(vx_end, 16.0, 0.05);
}

/* Everything at once over the stop-and-go drive: the balance closes with the brakes' and the
 * tyres' losses booked, and the car still follows the cycle. */
TEST(plant_energy_balance_real_drive)
{
    params_t p;
    cycle_t c;
    double vmin;
    test_params(&p);
    p.load_payload_kg = 300.0;
    p.road_grade_amplitude_pct = 5.0;
    p.road_grade_period_m = 200.0;
    p.brake_regen_decel_mps2 = 0.8;
    p.brake_regen_power_w = 30000.0;
    p.tyre_slip_stiffness = 15.0;
    if (init(&p) != 0 || short_cycle(&c) != 0) {
        return;
    }
    CHECK(drive(&c, &vmin) < 0.894);
    check_energy("real drive");
    CHECK(pl.e.brake > 0.0 && pl.e.slip > 0.0 && pl.e.grade != 0.0);
    CHECK(pl.hold && pl.brake_sw == 1);   /* held at the stop, pedal pressed */
    cycle_free(&c);
}

/* --- issue 22: the voltages, temperatures, dead time and saturation ----------------------------- */

/* On a dynamometer (speed locked at wm, current references id, iq), after 0.2 s to settle: the
 * means over 0.3 s of the recorded pole-voltage references in dq (each period's at its middle
 * angle), of the currents and of the true torque. */
typedef struct {
    double vd, vq, id, iq, tm;
} dyno_t;

static void dyno(const params_t *p, double wm, double id, double iq, dyno_t *out)
{
    const double vdc_lsb = p->sensing_vdc_full_scale_v / ldexp(1.0, (int)p->sensing_vdc_adc_bits);
    obs_sample_t s;
    plant_truth_t tr;
    uint64_t k, n_settle = (uint64_t)(0.2 * p->sensing_pwm_hz), n = (uint64_t)(0.3 * p->sensing_pwm_hz);
    memset(out, 0, sizeof *out);
    if (init(p) != 0) {
        return;
    }
    pl.mode = PLANT_CURRENT;
    pl.lock_speed = 1;
    pl.wm_radps = wm;
    pl.stuck = 0;
    pl.id_ref_a = id;
    pl.iq_ref_a = iq;
    for (k = 0; k < n_settle + n; k++) {
        /* the period that ends at this sample turned from th - we Ts to th */
        double th = pl.pp * pl.theta_m_rad - 0.5 * pl.pp * wm * pl.ts_s, vdc, v[3], al, be;
        int j;
        plant_step(&pl, 0.0, 0.0, &s, &tr);
        if (k < n_settle) {
            continue;
        }
        CHECK_EQ_INT(s.has_v, 1);
        vdc = (double)s.vdc_cnt * vdc_lsb;
        for (j = 0; j < 3; j++) {
            const uint16_t c = j == 0 ? s.va_cnt : j == 1 ? s.vb_cnt : s.vc_cnt;
            v[j] = ((double)c / p->sensing_pwm_period_cnt - 0.5) * vdc;
        }
        al = (2.0 * v[0] - v[1] - v[2]) / 3.0;   /* Clarke: the zero sequence drops out */
        be = (v[1] - v[2]) / sqrt(3.0);
        out->vd += (al * cos(th) + be * sin(th)) / (double)n;
        out->vq += (-al * sin(th) + be * cos(th)) / (double)n;
        out->id += tr.sig.id / (double)n;
        out->iq += tr.sig.iq / (double)n;
        out->tm += tr.sig.tm / (double)n;
    }
}

/* Steady state: vd = Rs id - we psi_q, vq = Rs iq + we (Ld id + lambda_f), written out here,
 * against the recorded references: they are what the modulator was asked for. */
static void check_voltage_equations(const dyno_t *d, double rs, double lambda, double psiq, double we,
                                    double dvd, double dvq, double tol_v)
{
    params_t p;
    params_defaults(&p);
    CHECK_NEAR(d->vd, rs * d->id - we * psiq + dvd, tol_v);
    CHECK_NEAR(d->vq, rs * d->iq + we * (p.motor_ld_h * d->id + lambda) + dvq, tol_v);
}

TEST(plant_recorded_voltages_meet_the_voltage_equations)
{
    params_t p;
    dyno_t d;
    double we = 4.0 * 300.0, dead_v, ii;
    params_defaults(&p);   /* 20 kHz: (we Ts / 2)^2 / 6 = 1.5e-4 of the voltage from the mean */
    dyno(&p, 300.0, -100.0, 200.0, &d);
    CHECK_NEAR(d.id, -100.0, 0.05);
    CHECK_NEAR(d.iq, 200.0, 0.05);
    /* -0.83 - 69.6 = -70.43 V and 1.66 + 64.8 = 66.46 V */
    check_voltage_equations(&d, 0.0083, 0.071, 0.29e-3 * d.iq, we, 0.0, 0.0, 0.05);

    /* 1.5 us of dead time at 20 kHz: each pole loses Vdc td fsw = 18 V against its current's
     * sign, a square wave whose fundamental, (4 / pi) 18 V = 22.9 V against the current vector,
     * the references carry on top of the equations (the harmonics average out over whole
     * turns). Its direction within 3 deg of the current's: the 6th-harmonic current ripple the
     * error itself drives (above the 1 kHz loop) moves the zero crossings (2.0 deg here). */
    p.plant_dead_time_s = 1.5e-6;
    p.plant_switching_hz = 20000.0;
    dead_v = 600.0 * 1.5e-6 * 20000.0;
    dyno(&p, 300.0, -100.0, 200.0, &d);
    {
        double ed = d.vd - (0.0083 * d.id - we * 0.29e-3 * d.iq);
        double eq = d.vq - (0.0083 * d.iq + we * (0.17e-3 * d.id + 0.071));
        double dir = atan2(ed, eq) - atan2(d.id, d.iq);   /* both from the q axis */
        ii = sqrt(ed * ed + eq * eq);
        CHECK_NEAR(ii, 4.0 / PI_D * dead_v, 0.01 * 4.0 / PI_D * dead_v);
        CHECK_NEAR(dir, 0.0, 3.0 * PI_D / 180.0);
    }
}

/* The magnet 80 degC and 3 % weak at delivery, the winding 100 degC, held (no losses' rise,
 * time constants of days): lambda_f = 0.071 * 0.97 * (1 - 0.0012 * 60), Rs = 0.0083 *
 * (1 + 0.0039 * 80); the winding sensor reads 100 degC in 1/16 degC. */
TEST(plant_flux_and_resistance_follow_the_temperatures)
{
    params_t p;
    dyno_t d;
    obs_sample_t s;
    plant_truth_t tr;
    double lambda = 0.071 * 0.97 * (1.0 - 0.0012 * 60.0), rs = 0.0083 * (1.0 + 0.0039 * 80.0);
    params_defaults(&p);
    p.thermal_model = 1.0;
    p.thermal_magnet_init_c = 80.0;
    p.thermal_winding_init_c = 100.0;
    p.thermal_magnet_r_k_per_w = p.thermal_winding_r_k_per_w = 0.0;
    p.thermal_iron_loss_w_per_radps2 = 0.0;
    p.thermal_magnet_tau_s = p.thermal_winding_tau_s = 1e6;
    p.thermal_sensor_noise_c = 0.0;
    p.plant_magnet_delivery = -0.03;
    dyno(&p, 300.0, -100.0, 200.0, &d);
    check_voltage_equations(&d, rs, lambda, 0.29e-3 * d.iq, 1200.0, 0.0, 0.0, 0.05);
    CHECK_NEAR(d.tm, 6.0 * d.iq * (lambda + (0.17e-3 - 0.29e-3) * d.id), 1e-3);
    plant_step(&pl, 0.0, 0.0, &s, &tr);
    CHECK_NEAR(tr.flux_wb, lambda, 1e-7);   /* the drift over 0.5 s: 3e-8 Wb */
    CHECK_NEAR(tr.magnet_c, 80.0, 1e-3);
    CHECK_NEAR(s.winding_c16, 1600, 1);
}

/* q saturation, psi_q = Lq iq / (1 + |iq| / 400): at iq = 300 A, 0.29e-3 * 300 / 1.75 Wb. */
TEST(plant_saturating_q_axis)
{
    params_t p;
    dyno_t d;
    double psiq;
    params_defaults(&p);
    p.plant_lq_sat_a = 400.0;
    dyno(&p, 300.0, -100.0, 300.0, &d);
    psiq = 0.29e-3 * d.iq / (1.0 + fabs(d.iq) / 400.0);
    CHECK_NEAR(d.iq, 300.0, 0.05);
    check_voltage_equations(&d, 0.0083, 0.071, psiq, 1200.0, 0.0, 0.0, 0.05);
    /* (3P/4)(psi_d iq - psi_q id) = 6 (0.054 * 300 + 0.0497 * 100) = 127.03 N m */
    CHECK_NEAR(d.tm, 6.0 * ((0.071 + 0.17e-3 * d.id) * d.iq - psiq * d.id), 1e-3);
    CHECK_NEAR(d.tm, 127.03, 0.05);
}

/* Its energy accounts close with the saturating q axis's co-energy too. */
TEST(plant_energy_balance_saturating)
{
    params_t p;
    cycle_t c;
    double vmin;
    test_params(&p);
    p.plant_lq_sat_a = 300.0;
    if (init(&p) != 0 || short_cycle(&c) != 0) {
        return;
    }
    (void)drive(&c, &vmin);
    check_energy("saturating q axis");
    cycle_free(&c);
}

/* The lumped node against its step response: 1000 W into 0.1 K/W from 25 degC settles at
 * 125 degC with tau = 300 s, 25 + 100 (1 - e^-1) = 88.21 degC after tau; the rotor takes
 * 1e-3 wm^2 + 0.2 P_cu = 90 + 200 W at 300 rad/s into 0.1 K/W: 25 + 29 (1 - e^-1) after its 900 s. */
TEST(thermal_step_response)
{
    params_t p;
    thermal_t th;
    uint64_t k;
    params_defaults(&p);
    p.sensing_pwm_hz = 1000.0;
    p.thermal_model = 1.0;
    p.thermal_winding_r_k_per_w = 0.1;
    p.thermal_winding_tau_s = 300.0;
    p.thermal_sensor_lag_s = 0.0;
    p.thermal_sensor_noise_c = 0.0;
    thermal_init(&th, &p);
    for (k = 0; k < 300000u; k++) {
        thermal_step(&th, 1000.0, 300.0);
    }
    CHECK_NEAR(th.winding_c, 25.0 + 100.0 * (1.0 - exp(-1.0)), 1e-6);
    CHECK_NEAR(thermal_sensor_c(&th), th.winding_c, 0.0);   /* no lag, no noise */
    CHECK_NEAR(thermal_rotor_loss_w(&th, 1000.0, 300.0), 290.0, 1e-9);
    for (; k < 900000u; k++) {
        thermal_step(&th, 1000.0, 300.0);
    }
    CHECK_NEAR(th.magnet_c, 25.0 + 29.0 * (1.0 - exp(-1.0)), 1e-6);
    p.thermal_model = 0.0;   /* off: held at the reference temperatures */
    thermal_init(&th, &p);
    thermal_step(&th, 1000.0, 300.0);
    CHECK_NEAR(th.magnet_c, 20.0, 0.0);
    CHECK_NEAR(th.winding_c, 20.0, 0.0);
}

/* The map plant --write-flux-map writes: psi_d = lambda_f (1 + delivery) + Ld id, psi_q the
 * saturating q axis, on the grid -600 .. 0 by 50 A (outer) x -600 .. 600 by 50 A. */
TEST(plant_flux_map_rows)
{
    params_t p;
    char line[128];
    FILE *f = tmpfile();
    int rows = 0, hand = 0;
    params_defaults(&p);
    p.plant_lq_sat_a = 400.0;
    p.plant_magnet_delivery = 0.04;
    CHECK(f != NULL);
    if (f == NULL || init(&p) != 0) {
        return;
    }
    CHECK_EQ_INT(plant_write_flux_map(&pl, f), 0);
    rewind(f);
    CHECK(fgets(line, sizeof line, f) != NULL && strcmp(line, "id_A,iq_A,psid_Wb,psiq_Wb\n") == 0);
    while (fgets(line, sizeof line, f) != NULL) {
        double id, iq, pd, pq;
        CHECK_EQ_INT(sscanf(line, "%lf,%lf,%lf,%lf", &id, &iq, &pd, &pq), 4);
        if (rows == 0) {
            CHECK(id == -600.0 && iq == -600.0);
        }
        if (id == -300.0 && iq == 400.0) {   /* 0.07384 - 0.051, 0.29e-3 * 400 / 2 */
            CHECK_NEAR(pd, 0.07384 - 0.051, 1e-9);
            CHECK_NEAR(pq, 0.058, 1e-9);
            hand++;
        }
        rows++;
    }
    CHECK_EQ_INT(rows, 13 * 25);
    CHECK_EQ_INT(hand, 1);
    fclose(f);
}
