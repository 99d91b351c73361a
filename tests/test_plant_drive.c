/* The plant's real drive (docs/paper.md "A real drive"): payload, grade profile, friction
 * brakes with the brake-light switch, tyre slip. Each check against a hand-derived number
 * (the climb's force, the blending split, the slip curve's slope) or an invariant (the energy
 * balance with brake and slip losses, friction bounding the acceleration). 10 kHz, short runs. */
#include "check.h"
#include "cycle.h"
#include "grade.h"
#include "params.h"
#include "plant.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static plant_t pl;   /* large; static keeps it off the (ASan-enlarged) stack */

static void drive_params(params_t *p)
{
    params_defaults(p);
    p->sensing_pwm_hz = 10000.0;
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

static int make_cycle(cycle_t *c, const double *t, const double *v, size_t n)
{
    char err[256];
    if (cycle_from_samples(c, t, v, n, err, sizeof err) != 0) {
        check_fail(__FILE__, __LINE__, "cycle: %s", err);
        return -1;
    }
    return 0;
}

/* (16) with the rolling term on the normal force, for mass m at speed v on angle phi. */
static double resistance(const params_t *p, double m, double phi, double v)
{
    return m * p->vehicle_gravity_m_s2 * (sin(phi) + p->vehicle_rolling_resistance * cos(phi)) +
           0.5 * p->vehicle_drag_coefficient * p->vehicle_air_density_kg_m3 *
               p->vehicle_frontal_area_m2 * v * v;
}

static void check_energy(const char *what)
{
    double res = plant_energy_residual_j(&pl);
    if (!(fabs(res) <= 2e-5 * fabs(pl.e.battery)) || pl.e.battery == 0.0) {
        check_fail(__FILE__, __LINE__, "%s: energy residual %.6g J of %.6g J from the cells", what,
                   res, pl.e.battery);
    }
}

/* --- payload and grade --------------------------------------------------------------------- */

/* A steady climb of a 5 % grade, 15 % heavier than the params say: the motor supplies
 * m g (sin phi + mu cos phi) + kair v^2 at the wheels, with the TRUE mass, plus Bm wm. */
TEST(plant_payload_climb_needs_true_mass_and_grade)
{
    static const double gx[1] = { 0.0 }, gp[1] = { 5.0 };
    params_t p;
    obs_sample_t s;
    plant_truth_t tr;
    char err[256];
    double v0 = 15.0, m, phi = atan(0.05), g, rw, wm, want, sum = 0.0;
    uint64_t k, n, n_avg = 0;
    drive_params(&p);
    p.load_payload_kg = 0.15 * p.vehicle_mass_kg;
    if (init(&p) != 0) {
        return;
    }
    CHECK_EQ_INT(plant_set_grade(&pl, gx, gp, 1, err, sizeof err), 0);
    m = p.vehicle_mass_kg * 1.15;
    g = p.vehicle_gear_ratio;
    rw = p.vehicle_wheel_radius_m;
    wm = v0 * g / rw;
    pl.wm_radps = wm;   /* already rolling */
    pl.stuck = 0;
    want = resistance(&p, m, phi, v0) * rw / g + p.motor_viscous_friction_nms * wm;
    n = (uint64_t)(4.0 * p.sensing_pwm_hz);
    for (k = 0; k < n; k++) {
        plant_step(&pl, v0, 0.0, &s, &tr);
        if (k >= n / 2) {
            sum += tr.sig.tm;
            n_avg++;
        }
    }
    CHECK_NEAR(sum / (double)n_avg, want, 1e-3 * want);
    CHECK_NEAR(tr.mass_kg, m, 1e-9);
    CHECK_NEAR(tr.grade_rad, phi, 1e-12);
    CHECK_NEAR(tr.sig.vx, v0, 0.005);
    /* the axle loads carry m g cos(phi) */
    CHECK_NEAR(tr.sig.fzf + tr.sig.fzr, m * p.vehicle_gravity_m_s2 * cos(phi), 1e-6);
    CHECK_NEAR(tr.distance_m, v0 * (double)n * pl.ts_s, 0.05);
    CHECK_EQ_INT(tr.brake, 0);   /* climbing: no pedal */

    p.load_payload_kg = -p.vehicle_mass_kg;
    CHECK(plant_init(&pl, &p, err, sizeof err) != 0 && strstr(err, "load.payload_kg") != NULL);
}

TEST(plant_grade_profile_interpolates_and_repeats)
{
    static const double gx[3] = { 0.0, 100.0, 200.0 }, gp[3] = { 0.0, 4.0, -2.0 };
    params_t p;
    char err[256];
    drive_params(&p);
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
    drive_params(&p);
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

static void write_text(const char *path, const char *text)
{
    FILE *f = fopen(path, "wb");
    CHECK(f != NULL);
    if (f != NULL) {
        fputs(text, f);
        fclose(f);
    }
}

static void expect_grade_error(const char *text, const char *want_after_path)
{
    char err[1024], want[1024];
    const char *path = test_tmp_path("grade.csv");
    grade_t g;
    write_text(path, text);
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
    write_text(path, "# hills\ndistance_m,grade_pct\n0,0\n\n150.5, -3.5\r\n# c\n400,2\n");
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
    drive_params(&p);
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
    drive_params(&p);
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
    drive_params(&p);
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
    drive_params(&p);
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
    drive_params(&p);
    p.tyre_slip_stiffness = 100.0;
    (void)launch(&p, &slip, &ax, &vx_end);
    CHECK(slip < 0.012);   /* mu 0.8 at most: atanh(0.8) / 100 = 0.011 */
    check_energy("stiff tyre");
    CHECK_NEAR(vx_end, 16.0, 0.05);
}

/* Everything at once over a stop-and-go drive: the balance closes with the brakes' and the
 * tyres' losses booked. */
TEST(plant_energy_balance_real_drive)
{
    static const double t[8] = { 0.0, 1.0, 8.0, 14.0, 18.0, 22.0, 24.0, 26.0 };
    static const double v[8] = { 0.0, 0.0, 14.0, 14.0, 6.0, 0.0, 0.0, 0.0 };
    params_t p;
    cycle_t c;
    obs_sample_t s;
    plant_truth_t tr;
    uint64_t k, n;
    drive_params(&p);
    p.load_payload_kg = 300.0;
    p.road_grade_amplitude_pct = 5.0;
    p.road_grade_period_m = 200.0;
    p.brake_regen_decel_mps2 = 0.8;
    p.brake_regen_power_w = 30000.0;
    p.tyre_slip_stiffness = 15.0;
    p.vehicle_efficiency = 0.95;
    if (init(&p) != 0 || make_cycle(&c, t, v, 8) != 0) {
        return;
    }
    n = (uint64_t)(26.0 * p.sensing_pwm_hz);
    for (k = 0; k < n; k++) {
        double vc, ac;
        cycle_eval(&c, (double)k * pl.ts_s, &vc, &ac);
        plant_step(&pl, vc, ac, &s, &tr);
    }
    check_energy("real drive");
    CHECK(pl.e.brake > 0.0 && pl.e.slip > 0.0 && pl.e.grade != 0.0);
    CHECK_EQ_INT(tr.brake, 1);   /* held at the stop */
    cycle_free(&c);
}
