/* The estimators (firmware/estimator.h) on their own, block by block, against a vehicle written
 * here in double precision: M a = (G eta / Rw)(Tm - Bm wm) - m g (sin(grade) + mu) - kair v^2
 * - Fbrake, M = m + delta-m, with the true mass, grade and brake force the estimator does not
 * know. The blocks' sums are made from that truth as the PWM task makes them (est_accumulate on
 * 20 samples of Q31 Tm and wm), so the test shares only the formats with the code under test. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "check.h"
#include "calibgen.h"
#include "can_dbc.h"
#include "can_msg.h"
#include "estimator.h"
#include "params.h"

#define DEG (3.14159265358979 / 180.0)

typedef struct {
    params_t p;
    obs_calib_t c;
    obs_scales_t fs;
    est_state_t s;
    est_result_t r;
    est_t out;          /* r in SI */
    /* the truth */
    double m, grade, fbrake, v, a, t;
    double x_wheel;     /* m the wheel has rolled (its angle, as the rotor's sensor counts it) */
    double tm_bias;     /* N m added to the torque the estimator sees (a model error) */
    double tm_k;        /* the block's factor of iq per the params' (est_acc_t tm_k; 0: none) */
    double wheel_extra; /* m/s added to the wheel speed it sees (spin) */
    double (*wm_err)(double t); /* rad/s the rotor speed it sees is off at time t (the PLL's
                                   error; the angle stays exact); NULL: none */
    unsigned brake;     /* EST_BRAKE_* given to the estimator */
    int held;           /* the brakes hold the car where it is (it does not move) */
    /* tyre.slip_stiffness > 0: the wheel turns on its own, driven by the motor against the
     * tyre's force mu(slip) Fz (the plant's tyre: mu = peak tanh(C slip / peak)) */
    double vw;          /* m/s: the wheel's speed, its rim's */
    double slip;        /* the slip ratio (vw - v) / max(v, vw, 0.5 m/s) */
    double ft;          /* N: the driven tyre's force */
    double road_mu;     /* the road's peak mu where it is not the params' tyre.peak_mu (0) */
} bench_t;

static void bench_init(bench_t *b, double m_true, void (*tweak)(params_t *))
{
    char err[256];
    memset(b, 0, sizeof *b);
    params_defaults(&b->p);
    if (tweak != NULL) {
        tweak(&b->p);
    }
    if (calibgen_build(&b->p, &b->c, &b->fs, err, sizeof err) != 0) {
        check_fail(__FILE__, __LINE__, "calibgen_build: %s", err);
    }
    estimator_init(&b->s, calib_accept(&b->c, NULL));
    estimator_result_reset(calib_accept(&b->c, NULL), &b->r);
    b->m = m_true;
    b->brake = EST_BRAKE_RELEASED;
}

static double q31(double x, double fs) { return floor(x / fs * 2147483648.0); }

/* One block of the true vehicle under motor torque tm (N m): 20 samples, Euler at the PWM
 * rate, then the estimator's block. */
static void bench_block(bench_t *b, double tm)
{
    const params_t *p = &b->p;
    double g = p->vehicle_gravity_m_s2, rw = p->vehicle_wheel_radius_m, gr = p->vehicle_gear_ratio;
    double kair = 0.5 * p->vehicle_drag_coefficient * p->vehicle_air_density_kg_m3 *
                  p->vehicle_frontal_area_m2;
    double dm = p->vehicle_inertia_total_kgm2 * gr / (rw * rw);
    double ts = 1.0 / p->sensing_pwm_hz;
    est_acc_t acc = { .tm = 0, .wm = 0, .brake = EST_BRAKE_UNKNOWN, .theta = 0u };
    acc.tm_k = (q31_t)floor(b->tm_k * b->c.tm_k_iq);
    unsigned i;
    for (i = 0; i < 20u; i++) {
        obs_output_t o;
        double c_s = p->tyre_slip_stiffness, vw = c_s > 0.0 ? b->vw : b->v;
        double wm = vw * gr / rw;
        double fd = gr * p->vehicle_efficiency / rw * (tm - p->motor_viscous_friction_nms * wm);
        double res = b->m * g * (sin(b->grade) + (b->v > 0.0 ? p->vehicle_rolling_resistance : 0.0)) +
                     kair * b->v * b->v + (b->v > 0.0 ? b->fbrake : 0.0);
        if (c_s > 0.0) {
            /* the plant's tyre (front-driven): Fz = a2 W / (L + h mu), the rotating parts
             * (delta-m) on the wheel, the car on the tyre's force */
            double pk = b->road_mu > 0.0 ? b->road_mu : p->tyre_peak_mu, l = p->vehicle_cg_to_front_axle_m + p->vehicle_cg_to_rear_axle_m;
            double mu, fz;
            b->slip = (b->vw - b->v) / fmax(fmax(fabs(b->v), fabs(b->vw)), 0.5);
            mu = pk * tanh(c_s * b->slip / pk);
            fz = p->vehicle_cg_to_rear_axle_m * b->m * g * cos(b->grade) / (l + p->vehicle_cg_height_m * mu);
            b->ft = mu * fz;
            b->a = (b->ft - res) / b->m;
            b->vw += (fd - b->ft) / dm * ts;
        } else {
            b->a = (fd - res) / (b->m + dm);
        }
        b->v += b->a * ts;
        if (b->v < 0.0 || b->held) {
            b->v = 0.0;
            b->a = 0.0;
        }
        vw = c_s > 0.0 ? b->vw : b->v;
        b->t += ts;
        b->x_wheel += (vw + b->wheel_extra) * ts;
        memset(&o, 0, sizeof o);
        o.tm_q31 = (q31_t)q31(tm + b->tm_bias, b->fs.tm);
        o.wm_q31 = (q31_t)q31((vw + b->wheel_extra) * gr / rw +
                              (b->wm_err != NULL ? b->wm_err(b->t) : 0.0), b->fs.wm);
        est_accumulate(&acc, &o);
        if (i == 19u) {
            double turns = b->x_wheel / (2.0 * 3.14159265358979 * rw) * gr;
            double cnt = floor((turns - floor(turns)) * ldexp(1.0, (int)p->sensing_angle_bits));
            est_close(&acc, &o, b->brake, (uint32_t)cnt);
        }
    }
    estimator_block(&b->s, &b->c, &acc, &b->r);
    b->out.vx = b->r.vx_q31 / 2147483648.0 * b->fs.vx;
    b->out.ax = b->r.ax_q31 / 2147483648.0 * b->fs.ax;
    b->out.fx = b->r.fx_q31 / 2147483648.0 * b->fs.fx;
    b->out.fzf = b->r.fzf_q31 / 2147483648.0 * b->fs.fzf;
    b->out.fzr = b->r.fzr_q31 / 2147483648.0 * b->fs.fzr;
    b->out.mass = b->r.mass_q31 / 2147483648.0 * b->fs.mass;
    b->out.grade = b->r.grade_q31 / 2147483648.0 * b->fs.grade;
    b->out.fbrake = b->r.fbrake_q31 / 2147483648.0 * b->fs.fbrake;
    b->out.flags = b->r.status;
}

/* A drive with the torque changing: a speed that weaves between 8 and 22 m/s, the torque of
 * a speed loop around it plus a 0.5 Hz ripple (excitation). */
static double drive_torque(const bench_t *b)
{
    double v_ref = 15.0 + 7.0 * sin(2.0 * 3.14159265 * b->t / 40.0);
    double ff = (b->m * 9.81 * (sin(b->grade) + 0.013)) * 0.43 / 8.75;
    double tm = ff + 150.0 * (v_ref - b->v) + 80.0 * sin(2.0 * 3.14159265 * 0.5 * b->t);
    return tm > 300.0 ? 300.0 : (tm < -300.0 ? -300.0 : tm);
}

static void run_drive(bench_t *b, double seconds, double grade_amp, double *grade_sq,
                      double *vx_max_err, unsigned *n)
{
    unsigned k, blocks = (unsigned)(seconds * 1000.0);
    for (k = 0; k < blocks; k++) {
        b->grade = grade_amp * sin(2.0 * 3.14159265 * b->t / 90.0);
        bench_block(b, drive_torque(b));
        if (grade_sq != NULL && b->t > 120.0) {
            *grade_sq += (b->out.grade - b->grade) * (b->out.grade - b->grade);
            (*n)++;
        }
        if (vx_max_err != NULL && b->t > 1.0) {
            double e = fabs(b->out.vx - b->v);
            *vx_max_err = e > *vx_max_err ? e : *vx_max_err;
        }
    }
}

/* From rest to speed v: a speed loop with a 0.5 Hz torque ripple (excitation), +-300 N m. */
static void drive_to(bench_t *b, double v, double seconds)
{
    unsigned k, blocks = (unsigned)(seconds * 1000.0);
    for (k = 0; k < blocks; k++) {
        double ff = (b->m * 9.81 * (sin(b->grade) + 0.013)) * 0.43 / 8.75;
        double tm = ff + 150.0 * (v - b->v) + 40.0 * sin(2.0 * 3.14159265 * 0.5 * b->t);
        bench_block(b, tm > 300.0 ? 300.0 : (tm < -300.0 ? -300.0 : tm));
    }
}

static void start_rolling(bench_t *b, double v)
{
    drive_to(b, v, 15.0);
}

/* vx never drifts: a torque seen 10 % too high (a biased model acceleration) over a 20-minute
 * drive; the open integral of the same model would be off by tens of m/s. */
TEST(estimator_vx_drift_free)
{
    static bench_t b;
    double vx_err = 0.0, dist_t = 0.0, dist_e = 0.0, open_v = 0.0;
    unsigned k;
    bench_init(&b, 1450.0, NULL);
    b.tm_bias = 20.0;   /* N m: about 10 % of the cruise torque */
    start_rolling(&b, 10.0);
    for (k = 0; k < 1200000u; k++) {
        double tm = drive_torque(&b);
        bench_block(&b, tm);
        dist_t += b.v * 1e-3;
        dist_e += b.out.vx * 1e-3;
        open_v += 20.0 * 8.75 / 0.43 / (1450.0 + 246.5) * 1e-3;   /* what the bias alone adds */
        if (fabs(b.out.vx - b.v) > vx_err) {
            vx_err = fabs(b.out.vx - b.v);
        }
    }
    CHECK(vx_err < 0.05);
    CHECK_NEAR(dist_e / dist_t, 1.0, 0.003);
    CHECK(open_v > 100.0);   /* the bias would carry an open integral far away */
    /* the mass absorbs the torque error partly, the disturbance the rest: ax stays true */
    CHECK_NEAR(b.out.ax, b.a, 0.05);
}

static void m0_1015(params_t *p) { p->vehicle_mass_kg = 1015.0; }   /* truth 1450: -30 % */
static void m0_2175(params_t *p) { p->vehicle_mass_kg = 2175.0; }   /* truth 1450: +50 % */

static void mass_grade_case(void (*tweak)(params_t *))
{
    static bench_t b;
    double gsq = 0.0, vx_err = 0.0;
    unsigned n = 0;
    bench_init(&b, 1450.0, tweak);
    start_rolling(&b, 12.0);
    run_drive(&b, 300.0, 0.04, &gsq, &vx_err, &n);
    CHECK_NEAR(b.out.mass / 1450.0, 1.0, 0.015);
    CHECK(n > 0u && sqrt(gsq / n) < 0.3 * DEG);
    CHECK(vx_err < 0.15);
    CHECK((b.out.flags & OBS_ST_EST_CONVERGED) != 0u);
    /* Fz from the estimated mass and grade: the static part within 1.5 % of m g */
    CHECK_NEAR(b.out.fzf + b.out.fzr, 1450.0 * 9.81 * cos(b.grade), 0.015 * 1450.0 * 9.81);
}

TEST(estimator_mass_from_minus_30_percent) { mass_grade_case(m0_1015); }
TEST(estimator_mass_from_plus_50_percent) { mass_grade_case(m0_2175); }

/* The bounds: a truth far outside [mass_min_ratio, mass_max_ratio] m0 runs to the bound, and
 * the self-watch (est_watch.c) resets it there to m0 every watch_s (2 s) of updates at it. */
static void tight_bounds(params_t *p)
{
    p->estimator_mass_min_ratio = 1300.0 / 1450.0;
    p->estimator_mass_max_ratio = 1600.0 / 1450.0;
}

TEST(estimator_mass_bounds)
{
    static bench_t b;
    double lo[2] = { 1450.0, 1300.0 }, hi[2] = { 1600.0, 1450.0 }, truth[2] = { 2500.0, 900.0 };
    unsigned k;
    for (k = 0; k < 2u; k++) {
        double m_min = 1e9, m_max = 0.0;
        unsigned i;
        bench_init(&b, truth[k], tight_bounds);
        start_rolling(&b, 12.0);
        for (i = 0; i < 100000u; i++) {
            bench_block(&b, drive_torque(&b));
            m_min = fmin(m_min, b.out.mass);
            m_max = fmax(m_max, b.out.mass);
        }
        /* between m0 (the reset) and the bound (within the output's rounding), at both */
        CHECK(m_min > lo[k] - 0.5 && m_max < hi[k] + 0.5);
        CHECK_NEAR(k == 0u ? m_max : m_min, k == 0u ? hi[k] : lo[k], 2.0);
        CHECK(b.s.watch.resets >= 20u);
    }
}

/* The pack of the estimates with the status st: the mass's and the grade's raw values. */
static void can_na(const bench_t *b, uint32_t st, int32_t *mass_raw, int32_t *grade_raw)
{
    can_calib_t cc;
    can_frame_t f;
    obs_output_t o;
    char err[256];
    memset(&o, 0, sizeof o);
    o.mass_q31 = b->r.mass_q31;
    o.grade_q31 = b->r.grade_q31;
    o.status = st;
    CHECK(can_calib_build(&b->p, &b->fs, &cc, err, sizeof err) == 0);
    can_pack(&f, CAN_MSG_mass, 0u, &o, &cc);
    *mass_raw = (int32_t)(f.data[CAN_BYTE_mass] | (f.data[CAN_BYTE_mass + 1] << 8));
    *grade_raw = can_raw16(&f, CAN_BYTE_grade);
}

/* The self-watch on a wrong params mass far outside the bounds (the truth 1.3 times their top,
 * 2.6 times m0): the RLS runs the mass to the bound and holds it there, so the first reset
 * comes watch_s (2 s, 100 RLS updates of 20 ms) after the first update that finds it within
 * 1/64 of the bound; the mass climbs back and is reset again and again, never converges (not
 * available on CAN from the first reset on), and the grade is flagged most of the time (each
 * reset resets it too, and it is valid again watch_s after). */
TEST(estimator_watch_mass_at_bound)
{
    static bench_t b;
    double t_bound = -1.0, t_reset = -1.0;
    unsigned i, flagged = 0u, conv = 0u, n = 0u;
    int32_t mr, gr;
    bench_init(&b, 3770.0, NULL);   /* m0 1450, bounds 725 .. 2900 */
    for (i = 0; i < 60000u; i++) {
        bench_block(&b, i < 15000u ? 150.0 * (12.0 - b.v) + 60.0 : drive_torque(&b));
        if (t_bound < 0.0 && b.s.watch.m_n == 1u) {   /* the first update held at it */
            t_bound = b.t;
        }
        if (t_reset < 0.0 && (b.out.flags & OBS_ST_EST_RESET) != 0u) {
            t_reset = b.t;
        }
        if (t_reset >= 0.0) {
            flagged += (b.out.flags & OBS_ST_EST_RESET) != 0u;
            conv += (b.out.flags & OBS_ST_EST_CONVERGED) != 0u;
            n++;
        }
    }
    printf("note: mass at its bound from %.2f s, first reset %.2f s, %u resets, flagged %u of "
           "%u blocks since\n", t_bound, t_reset, b.s.watch.resets, flagged, n);
    /* 99 more updates 20 ms apart, then the result two blocks late */
    CHECK(t_bound > 0.0 && t_reset > t_bound + 1.97 && t_reset < t_bound + 2.01);
    CHECK(b.s.watch.resets >= 10u && flagged > n / 2u);
    CHECK_EQ_INT(conv, 0u);
    can_na(&b, b.out.flags, &mr, &gr);
    CHECK_EQ_INT(mr, (int32_t)CAN_URAW_NA);
    CHECK_EQ_INT(gr, CAN_RAW_NA);
    can_na(&b, OBS_ST_EST_CONVERGED, &mr, &gr);   /* the same values valid: not NA */
    CHECK(mr != (int32_t)CAN_URAW_NA && gr != CAN_RAW_NA);
}

/* A light car (500 kg, so that the bench's 300 N m climbs it) driving onto a grade beyond the
 * bound (0.6 rad against 0.5: x2 stops at g (mu + sin 0.5)) from 30 s to 60 s, then 0.02 rad.
 * The error left, (m / M) g (sin 0.6 - sin 0.5) = 0.8 m/s^2, is below watch_innovation_mps2:
 * only the grade's bound resets it, watch_s after x2 reaches it; the mass stays. The flag
 * stands while the grade is beyond, and clears watch_s of updates after it is back within (one
 * sub-period window and the grade's settling, well under 1 s, plus watch_s). */
static void light(params_t *p) { p->vehicle_mass_kg = 500.0; }

static void grade_step_run(bench_t *b, double beyond, double *t_on, double *t_off, double *m_min,
                           unsigned *before)
{
    unsigned i;
    *t_on = *t_off = -1.0;
    *m_min = 1e9;
    *before = 0u;
    bench_init(b, 500.0, light);
    for (i = 0; i < 90000u; i++) {
        double ff, tm;
        b->grade = (b->t >= 30.0 && b->t < 60.0) ? beyond : 0.02;
        ff = (b->m * 9.81 * (sin(b->grade) + 0.013)) * 0.43 / 8.75;
        tm = ff + 150.0 * (12.0 - b->v) + 20.0 * sin(2.0 * 3.14159265 * 0.5 * b->t);
        bench_block(b, tm > 300.0 ? 300.0 : (tm < -300.0 ? -300.0 : tm));
        if ((b->out.flags & OBS_ST_EST_RESET) != 0u) {
            *before += b->t < 30.0;
            *t_on = *t_on < 0.0 ? b->t : *t_on;
            *t_off = -1.0;
        } else if (*t_on > 0.0 && *t_off < 0.0) {
            *t_off = b->t;
        }
        if (b->t > 30.0) {
            *m_min = fmin(*m_min, b->out.mass);
        }
    }
}

TEST(estimator_watch_grade_at_bound)
{
    static bench_t b;
    double t_on, t_off, m_min;
    unsigned before;
    int32_t mr, gr;
    grade_step_run(&b, 0.6, &t_on, &t_off, &m_min, &before);
    printf("note: grade 0.6 rad from 30 s to 60 s: EST_RESET %.2f .. %.2f s, %u resets, mass "
           "%.1f kg at least\n", t_on, t_off, b.s.watch.resets, m_min);
    CHECK_EQ_INT(before, 0u);
    CHECK(t_on > 32.0 && t_on < 33.0);
    CHECK(t_off > 62.0 && t_off < 63.0);
    CHECK(m_min > 500.0 * 0.97);                    /* the mass was not reset */
    CHECK((b.out.flags & OBS_ST_EST_CONVERGED) != 0u);
    can_na(&b, OBS_ST_EST_RESET | OBS_ST_EST_CONVERGED, &mr, &gr);
    CHECK(mr != (int32_t)CAN_URAW_NA);
    CHECK_EQ_INT(gr, CAN_RAW_NA);
}

/* The same at 0.9 rad: the error left, (m / M) g (sin 0.9 - sin 0.5) = 2.8 m/s^2, is beyond
 * watch_innovation_mps2 (2), so the implausible innovation resets mass and grade both: the
 * mass drops back to m0 (here the truth) and converges again (converged_s, 10 s of updates). */
TEST(estimator_watch_innovation)
{
    static bench_t b;
    double t_on, t_off, m_min;
    unsigned before;
    grade_step_run(&b, 0.9, &t_on, &t_off, &m_min, &before);
    printf("note: grade 0.9 rad from 30 s to 60 s: EST_RESET %.2f .. %.2f s, %u resets\n", t_on,
           t_off, b.s.watch.resets);
    CHECK_EQ_INT(before, 0u);
    CHECK(t_on > 32.0 && t_on < 33.0);
    CHECK(t_off > 62.0 && t_off < 63.0);
    CHECK(b.s.watch.resets >= 1u);
    CHECK((b.out.flags & OBS_ST_EST_CONVERGED) != 0u);
    CHECK_NEAR(b.out.mass, 500.0, 15.0);
}

/* A covariance collapsed at its floor (mass_cov_init = mass_cov_min = 1e-6: the mass cannot
 * move) with the car 40 % heavier than m0: the mass's residual (its update's error) stands at
 * 0.11 m/s^2 on average from about 10 s on (measured here: the misfit x1 0.59 against 0.41 on
 * the deviations of the regressor from its mean), above a quarter of watch_innovation_mps2
 * (0.3 here: 0.075), so watch_s after it has risen the covariance reopens (to mass_cov_max) and
 * the mass is learned. No batch start (it would find the mass without the covariance). */
static void collapsed(params_t *p)
{
    p->estimator_mass_cov_init = 1e-6;
    p->estimator_mass_cov_min = 1e-6;
    p->estimator_batch_s = 0.0;
    p->estimator_watch_innovation_mps2 = 0.3;
}

TEST(estimator_watch_covariance_floor)
{
    static bench_t b;
    double t_on = -1.0, m_at_on = 0.0;
    unsigned i;
    bench_init(&b, 1450.0 * 1.4, collapsed);
    for (i = 0; i < 120000u; i++) {
        bench_block(&b, drive_torque(&b));
        if (t_on < 0.0 && (b.out.flags & OBS_ST_EST_RESET) != 0u) {
            t_on = b.t;
            m_at_on = b.out.mass;
        }
    }
    printf("note: collapsed covariance: EST_RESET from %.2f s (mass %.1f kg then), %u resets, "
           "mass at the end %.1f kg (truth %.1f)\n", t_on, m_at_on, b.s.watch.resets, b.out.mass,
           1450.0 * 1.4);
    CHECK(t_on > 8.0 && t_on < 16.0);
    CHECK_NEAR(m_at_on, 1450.0, 30.0);   /* it had not moved */
    CHECK_NEAR(b.out.mass / (1450.0 * 1.4), 1.0, 0.015);
    CHECK((b.out.flags & (OBS_ST_EST_RESET | OBS_ST_EST_CONVERGED)) == OBS_ST_EST_CONVERGED);
}

/* The grade's covariance collapsed at its floor (grade_cov_init = grade_cov_min = 1e-5, no
 * forgetting, so that it stays there) and a grade step of 0.1 rad at 30 s: x2 cannot follow,
 * the error stays at about (m / M) g sin 0.1, 0.93 m/s^2 (below watch_innovation_mps2), once
 * the window (10 sub-periods, 0.2 s) has the step in full, and its mean over watch_n = 100
 * updates, e (1 - exp(-n / 100)), passes a quarter of the threshold (0.5) after n = 77 updates
 * (e = 0.93) to 100 (e = 0.79, the share of the step the speed loop's torque shows at once);
 * 100 updates later (watch_s) the covariance reopens: the flag at 30 + (10 + 177 .. 200) x
 * 0.02 = 33.7 .. 34.2 s (measured 34.04). The grade is then learned, once. */
static void grade_collapsed(params_t *p)
{
    p->estimator_grade_cov_init = 1e-5;
    p->estimator_grade_cov_min = 1e-5;
    p->estimator_rls_grade_forgetting = 1.0;
}

TEST(estimator_watch_grade_covariance_floor)
{
    static bench_t b;
    double t_on = -1.0;
    unsigned i;
    bench_init(&b, 1450.0, grade_collapsed);
    for (i = 0; i < 60000u; i++) {
        b.grade = b.t >= 30.0 ? 0.1 : 0.0;
        bench_block(&b, drive_torque(&b));
        if (t_on < 0.0 && (b.out.flags & OBS_ST_EST_RESET) != 0u) {
            t_on = b.t;
        }
    }
    printf("note: collapsed grade covariance, a step of 0.1 rad at 30 s: EST_RESET from %.2f s, "
           "%u resets, grade at the end %.4f rad\n", t_on, b.s.watch.resets, b.out.grade);
    CHECK(t_on > 33.7 && t_on < 34.2);
    CHECK_EQ_INT(b.s.watch.resets, 1u);
    CHECK_NEAR(b.out.grade, 0.1, 0.005);
    CHECK((b.out.flags & OBS_ST_EST_RESET) == 0u);
}

/* Chatter (est_switch.c): an edge adds 1 / (Tb switch_chatter_hz) = 200 blocks to a bucket
 * that leaks one a block and trips beyond 1000. The switch toggling every 50 blocks: 150 more
 * per edge after the first's 200, beyond 1000 at the 7th edge, 300 blocks after the first.
 * Toggling every 300 blocks (3.3 edges/s) it leaks faster than it fills: never. */
static unsigned chatter_run(unsigned every, unsigned blocks)
{
    static bench_t b;
    unsigned i, first = 0u;
    bench_init(&b, 1450.0, NULL);
    start_rolling(&b, 12.0);
    for (i = 0; i < blocks; i++) {
        b.brake = ((i / every) & 1u) ? EST_BRAKE_PRESSED : EST_BRAKE_RELEASED;
        bench_block(&b, drive_torque(&b));
        if (first == 0u && (b.out.flags & OBS_ST_FAULT_BRAKE_SWITCH) != 0u) {
            first = i + 1u;
        }
    }
    return first;
}

TEST(estimator_switch_chatter)
{
    unsigned fast = chatter_run(50u, 5000u), slow = chatter_run(300u, 60000u);
    printf("note: chatter every 50 blocks: FAULT_BRAKE_SWITCH at block %u; every 300: %u\n", fast,
           slow);
    /* the 7th edge is at block 350 (the first at 50); the bit is out two blocks later */
    CHECK(fast >= 350u && fast <= 353u);
    CHECK_EQ_INT(slow, 0u);
}


/* The gating: below rls_min_speed_mps, and while braking plus brake_hold_s after it, mass and
 * grade do not move (bit for bit), however wrong they are (the grade not carried under the
 * brake: grade_carry_m = 0). The RLS's gate: the batch start (its own test below), which
 * reads the mass from the first moving block on, is off (the crawl here jumps back in speed). */
static void no_carry(params_t *p)
{
    p->estimator_grade_carry_m = 0.0;
    p->estimator_batch_s = 0.0;
}

TEST(estimator_gating)
{
    static bench_t b;
    est_result_t before, reset;
    unsigned k;
    double v_lo, v_hi;
    bench_init(&b, 1800.0, no_carry);
    reset = b.r;
    v_hi = 0.95 * b.p.estimator_rls_min_speed_mps;   /* below it: crawl with changing torque */
    v_lo = 0.6 * b.p.estimator_rls_min_speed_mps;
    b.v = v_lo;
    for (k = 0; k < 20000u; k++) {
        bench_block(&b, 60.0 + 50.0 * sin(k * 1e-3 * 3.0));
        if (b.v > v_hi) {
            b.v = v_lo;
        }
    }
    CHECK_EQ_INT(b.r.mass_q31, reset.mass_q31);
    CHECK_EQ_INT(b.r.grade_q31, reset.grade_q31);
    /* at speed, pressed brake: frozen through the brake and brake_hold_s after it */
    start_rolling(&b, 20.0);
    before = b.r;
    b.brake = EST_BRAKE_PRESSED;
    b.fbrake = 3000.0;
    for (k = 0; k < 3000u; k++) {
        bench_block(&b, 50.0 * sin(k * 1e-3 * 5.0));
    }
    CHECK_EQ_INT(b.r.mass_q31, before.mass_q31);
    CHECK_EQ_INT(b.r.grade_q31, before.grade_q31);
    CHECK((b.out.flags & OBS_ST_BRAKING) != 0u);
    b.brake = EST_BRAKE_RELEASED;
    b.fbrake = 0.0;
    for (k = 0; k < 400u; k++) {   /* within the 0.5 s hold (brake_hold_s) */
        bench_block(&b, drive_torque(&b));
    }
    CHECK_EQ_INT(b.r.mass_q31, before.mass_q31);
    CHECK_EQ_INT(b.r.grade_q31, before.grade_q31);
    CHECK((b.out.flags & OBS_ST_BRAKING) == 0u);
    CHECK_EQ_INT(b.r.fbrake_q31, 0);
    for (k = 0; k < 3000u; k++) {   /* after it, the RLS moves again */
        bench_block(&b, drive_torque(&b));
    }
    CHECK(b.r.mass_q31 != before.mass_q31);
}

/* A launch from rest up a 3 % grade, the car 15 % heavier than the params say: the torque of a
 * driver's launch, up to 190 N m in 0.7 s and back to 150, plus a 1 Hz ripple. The mass is
 * learned within the launch, before the car reaches 3 m/s (the RLS's speed gate before this
 * test): measured -0.12 % at 2 s (2.2 m/s; the RLS alone: -3.2 %) against the params' -13 %.
 * And with the PLL's speed noise on the wheel speed (white from block to block, 14 mm/s rms:
 * what the 12-bit angle leaves through the 50 Hz loop on the real drive; a fixed LCG), 8 seeds
 * move that by at most 1.9 % (the RLS alone: 1.7 %, with the sub-period's mean speed; the last
 * block's speed, as before, moved it by up to 9.3 %). The
 * double model is the bench's vehicle. */
static double launch_torque(double t)
{
    double ramp = t < 0.7 ? 190.0 * t / 0.7 : (t < 1.5 ? 190.0 - 40.0 * (t - 0.7) / 0.8 : 150.0);
    return ramp + 25.0 * sin(2.0 * 3.14159265 * 1.0 * t);
}

static double launch_mass_err(double seconds, double noise, uint32_t seed, double *v_end)
{
    static bench_t b;
    uint32_t lcg = seed;
    unsigned k, blocks = (unsigned)(seconds * 1000.0);
    bench_init(&b, 1667.5, NULL);
    b.grade = atan(0.03);
    for (k = 0; k < blocks; k++) {
        double u = 0.0;
        unsigned j;
        for (j = 0; j < 12u; j++) {   /* about Gaussian, rms 1 */
            lcg = lcg * 1664525u + 1013904223u;
            u += (double)(lcg >> 8) / 16777216.0;
        }
        b.wheel_extra = b.v > 0.0 ? noise * (u - 6.0) : 0.0;
        bench_block(&b, launch_torque(b.t));
    }
    *v_end = b.v;
    return b.out.mass / 1667.5 - 1.0;
}

TEST(estimator_mass_at_the_launch)
{
    double v = 0.0, worst = 0.0, clean = launch_mass_err(2.0, 0.0, 0u, &v);
    uint32_t seed;
    for (seed = 1u; seed <= 8u; seed++) {
        double v_n, e = launch_mass_err(2.0, 0.014, seed, &v_n);
        worst = fabs(e - clean) > worst ? fabs(e - clean) : worst;
    }
    printf("note: launch: mass %+.2f %% at 2 s (%.2f m/s; the params' -13.0 %%), the noise's "
           "effect at most %.2f %% (8 seeds)\n", 100.0 * clean, v, 100.0 * worst);
    CHECK(v < 3.0);
    CHECK(fabs(clean) < 0.04);
    CHECK(worst < 0.03);
}

/* The batch start (batch_s) on a launch whose torque changes gently (as HWFET's): from 0.1 s
 * held at rest up a 3 % grade, the car 15 % heavier than the params, the torque rising from
 * 100 to 160 N m over 4 s without a ripple. The RLS's deviations from its 0.4 s means see almost no
 * excitation there; the batch's least squares over the launch's whole span (the speed's
 * curvature against the torque's, the grade a constant deceleration) reads the mass by the
 * batch's end: measured -0.87 % at 2.5 s and at 10 s (+3.7 % with the speeds relative to the
 * start's, not to the batch's reference: the held sub-period's grade deceleration); without
 * the batch (batch_s 0) the mass has not moved from the params' -13.0 % at 2.5 s. The double model is the bench's vehicle. */
static void no_batch(params_t *p) { p->estimator_batch_s = 0.0; }

static double gentle_launch_err(void (*tweak)(params_t *), double seconds)
{
    static bench_t b;
    unsigned k, blocks = (unsigned)(seconds * 1000.0);
    bench_init(&b, 1667.5, tweak);
    b.grade = atan(0.03);
    b.held = 1;   /* 0.1 s at rest before (a drive starts at rest) */
    for (k = 0; k < 100u; k++) {
        bench_block(&b, 0.0);
    }
    b.held = 0;
    b.t = 0.0;
    for (k = 0; k < blocks; k++) {
        bench_block(&b, 100.0 + 15.0 * b.t);
    }
    return b.out.mass / 1667.5 - 1.0;
}

TEST(estimator_batch_start)
{
    double e_batch = gentle_launch_err(NULL, 2.5), e_rls = gentle_launch_err(no_batch, 2.5);
    double e_later = gentle_launch_err(NULL, 10.0);
    printf("note: gentle launch: mass %+.2f %% at 2.5 s with the batch start, %+.2f %% without "
           "(the params' -13.0 %%); %+.2f %% at 10 s\n", 100.0 * e_batch, 100.0 * e_rls,
           100.0 * e_later);
    CHECK(fabs(e_batch) < 0.01);
    CHECK(fabs(e_rls) > 0.05);
    CHECK(fabs(e_later) < 0.01);
}

/* The batch start's travel beyond half a turn of the rotor per block (3 142 rad/s at 1 kHz): a
 * small fast motor (G / Rw = 400: one turn a block is 15.7 m/s) launching from rest at about
 * 3 m/s^2 over the batch's 4 s, past 3 142 rad/s (7.9 m/s) a second before its end, 4 385 rad/s
 * at it, the params' mass 15 % light. The angle's difference alone aliases there, by a turn a
 * block (the sub-period's speed 15.7 m/s low, within the batch's bounds): measured -56.5 %;
 * around the rotor speed's prediction it is the travel: +0.01 %. */
static void fast_rotor(params_t *p)
{
    p->vehicle_gear_ratio = 40.0;
    p->vehicle_wheel_radius_m = 0.1;
    p->vehicle_inertia_total_kgm2 = 0.05;
    p->sensing_max_speed_radps = 6000.0;
    p->estimator_batch_s = 4.0;
}

TEST(estimator_batch_travel_beyond_half_a_turn)
{
    static bench_t b;
    unsigned k;
    double w_max = 0.0;
    bench_init(&b, 1667.5, fast_rotor);
    b.held = 1;
    for (k = 0; k < 100u; k++) {
        bench_block(&b, 0.0);
    }
    b.held = 0;
    b.t = 0.0;
    for (k = 0; k < 4100u; k++) {
        bench_block(&b, 14.0 + 5.0 * b.t);
        w_max = fmax(w_max, b.v * 400.0);
    }
    printf("note: fast rotor: %.0f rad/s at the batch's end, mass %+.2f %%\n", w_max,
           100.0 * (b.out.mass / 1667.5 - 1.0));
    CHECK(w_max > 4000.0);
    CHECK_NEAR(b.out.mass / 1667.5, 1.0, 0.01);
}

/* A slow sub-rate (rls_rate_hz 1: sub-periods of 1000 blocks) at 40 m/s: the sub-period's
 * rotor travel (130 turns, 2^39 in turn32; the sum of wheel speeds it replaced, 2.6e9 in V)
 * needs more than 32 bits. The car 15 % heavier than the params
 * (-13 %): measured -4.2 % after 600 s at one update per second, without a batch start (2 s
 * are 2 sub-periods here, fewer than its reference needs: calibgen refuses them); a 32-bit
 * sum, saturated, read +74 %. */
static void slow_rls(params_t *p)
{
    p->estimator_rls_rate_hz = 1.0;
    p->estimator_rls_window_s = 4.0;
    p->estimator_batch_s = 0.0;   /* 2 s are 2 sub-periods here, fewer than the batch needs */
}

TEST(estimator_slow_sub_rate_at_speed)
{
    static bench_t b;
    unsigned k;
    bench_init(&b, 1667.5, slow_rls);
    drive_to(&b, 40.0, 60.0);
    for (k = 0; k < 600000u; k++) {   /* 600 s at 38-42 m/s, the torque weaving */
        double v_ref = 40.0 + 2.0 * sin(2.0 * 3.14159265 * b.t / 30.0);
        double ff = (b.m * 9.81 * 0.013 + 0.4733 * b.v * b.v) * 0.43 / 8.75;
        bench_block(&b, ff + 150.0 * (v_ref - b.v) + 60.0 * sin(2.0 * 3.14159265 * b.t / 8.0));
    }
    printf("note: 1 Hz sub-rate at %.1f m/s: mass %+.2f %%\n", b.v, 100.0 * (b.out.mass / 1667.5 - 1.0));
    CHECK(b.v > 35.0);
    CHECK_NEAR(b.out.mass / 1667.5, 1.0, 0.06);
}

/* The same slow sub-rate on a long 35 % climb (0.336 rad) with a car of 2500 kg: the drive
 * force weaves around 9.3 kN, so the sub-period's sum of the drive force (1000 blocks, F = Q8 N)
 * passes 2^31 (8.4 kN of mean force) as the travel's sum does. The regression's z and phi are
 * then the true ones: the mass and grade within the bench's 6 % and 0.5 deg (measured -3.0 %,
 * +0.24 deg, without a batch start as above). A 32-bit sum, saturated, cut the force's mean at
 * 8.4 kN: measured +5.6 %, -2.8 deg (-23.9 %, +3.7 deg before the batch start). */
TEST(estimator_slow_sub_rate_climbing)
{
    static bench_t b;
    unsigned k;
    double m_true = 2500.0, dm = 5.209 * 8.75 / (0.43 * 0.43);
    bench_init(&b, m_true, slow_rls);
    b.grade = 0.336;
    for (k = 0; k < 900000u; k++) {   /* 900 s at 16-24 m/s up the hill, the torque weaving */
        double v_ref = k < 30000u ? 20.0 * k / 30000.0 : 20.0 + 4.0 * sin(2.0 * 3.14159265 * b.t / 30.0);
        double ff = (m_true * 9.81 * (sin(b.grade) + 0.013) + 0.4733 * b.v * b.v) * 0.43 / 8.75;
        double acc = k < 30000u ? 20.0 / 30.0 : 0.0;
        bench_block(&b, ff + (m_true + dm) * acc * 0.43 / 8.75 + 150.0 * (v_ref - b.v) +
                        60.0 * sin(2.0 * 3.14159265 * b.t / 8.0));
    }
    printf("note: 1 Hz sub-rate, 35 %% climb at %.1f m/s: mass %+.2f %%, grade %+.2f deg\n", b.v,
           100.0 * (b.out.mass / m_true - 1.0), (b.out.grade - b.grade) / DEG);
    CHECK(b.v > 15.0);
    CHECK_NEAR(b.out.mass / m_true, 1.0, 0.06);
    CHECK_NEAR(b.out.grade, b.grade, 0.5 * DEG);
}

/* The brake force on a synthetic stop: 25 m/s, the pedal pressed, the force ramping to 8 kN
 * in 0.5 s, held, and released at 5 m/s; regeneration 40 N m meanwhile. With the switch, and
 * without it (detected as an unexplained deceleration, slightly later). */
static void braking_case(unsigned brake_known, double tol)
{
    static bench_t b;
    double sq = 0.0, peak = 8000.0, t0;
    unsigned n = 0, k;
    bench_init(&b, 1450.0, NULL);
    drive_to(&b, 25.0, 90.0);   /* mass and grade converge first */
    for (k = 0; k < 1000u; k++) {
        bench_block(&b, 60.0);
    }
    t0 = b.t;
    b.brake = brake_known ? EST_BRAKE_PRESSED : EST_BRAKE_UNKNOWN;
    while (b.v > 5.0) {
        double tb = b.t - t0;
        b.fbrake = peak * (tb < 0.5 ? tb / 0.5 : 1.0);
        bench_block(&b, -40.0);
        if (tb > 0.1) {
            sq += (b.out.fbrake - b.fbrake) * (b.out.fbrake - b.fbrake);
            n++;
        }
        CHECK(fabs(b.out.vx - b.v) < 0.15);
    }
    CHECK(n > 100u && sqrt(sq / n) < tol * peak);
    CHECK((b.out.flags & OBS_ST_BRAKING) != 0u);
    b.fbrake = 0.0;
    b.brake = brake_known ? EST_BRAKE_RELEASED : EST_BRAKE_UNKNOWN;
    for (k = 0; k < 2000u; k++) {
        bench_block(&b, 60.0);
    }
    CHECK((b.out.flags & OBS_ST_BRAKING) == 0u);
    CHECK_NEAR(b.out.fbrake, 0.0, 1.0);
    CHECK_NEAR(b.out.ax, b.a, 0.05);
}

TEST(estimator_brake_force) { braking_case(1u, 0.08); }
TEST(estimator_brake_force_no_switch) { braking_case(0u, 0.15); }

/* The PLL's speed error, correlated over tens of ms (its bandwidth): 0.3 rad/s of rotor speed at
 * 7 Hz plus 0.2 at 13 Hz (0.25 rad/s rms, 12 mm/s of wheel speed), the rotor's angle exact. A
 * cruise of 30 s on the weaving drive around 20 m/s, then the pedal pressed with 8 kN of
 * friction (regeneration 40 N m) down to 5 m/s, read from 1 s after the press (the force's
 * step settled). vx's update from the rotor's travel leaves the error out of the disturbance:
 * ax within 0.015 m/s^2 rms of the car's on the cruise and 0.06 under the brake, the brake
 * force within 100 N rms. Measured 0.0017, 0.0057 m/s^2, 10 N (the same without the error:
 * the travel's counts; 0.0045, 0.018, 30 N with one block's travel instead of 8 blocks');
 * with vx updated from the block's last speed (1b16f9a) 0.050, 0.18 m/s^2, 345 N (0.0005,
 * 0.0001 m/s^2, 0.3 N without the error). */
static double pll_err(double t)
{
    return 0.3 * sin(2.0 * 3.14159265 * 7.0 * t) + 0.2 * sin(2.0 * 3.14159265 * 13.0 * t);
}

TEST(estimator_pll_speed_error)
{
    static bench_t b;
    double cruise_sq = 0.0, ax_sq = 0.0, fb_sq = 0.0, t0;
    unsigned k, n = 0;
    bench_init(&b, 1450.0, NULL);
    b.wm_err = pll_err;
    drive_to(&b, 20.0, 60.0);
    for (k = 0; k < 30000u; k++) {
        bench_block(&b, drive_torque(&b));
        cruise_sq += (b.out.ax - b.a) * (b.out.ax - b.a);
    }
    b.brake = EST_BRAKE_PRESSED;
    b.fbrake = 8000.0;
    t0 = b.t;
    while (b.v > 5.0) {
        bench_block(&b, -40.0);
        if (b.t - t0 > 1.0) {
            ax_sq += (b.out.ax - b.a) * (b.out.ax - b.a);
            fb_sq += (b.out.fbrake - b.fbrake) * (b.out.fbrake - b.fbrake);
            n++;
        }
    }
    printf("note: PLL speed error: ax %.4f m/s^2 rms cruising, %.4f braking, the brake %.1f N "
           "rms\n", sqrt(cruise_sq / 30000.0), sqrt(ax_sq / n), sqrt(fb_sq / n));
    CHECK(n > 1000u);
    CHECK(sqrt(cruise_sq / 30000.0) < 0.015);
    CHECK(sqrt(ax_sq / n) < 0.06);
    CHECK(sqrt(fb_sq / n) < 100.0);
}

/* Series brake blending (brake_blending = 1, limits 1.5 m/s^2 and 60 kW as the real drive's):
 * the pedal pressed while the motor regenerates below its limit is regeneration alone, so the
 * grade goes on following the road (a ramp of 3 % in 8 s) and no brake force is reported;
 * without blending the same drive freezes the grade and reads its change as a brake. At the
 * limit (the motor brakes with 1.5 m g, the friction brakes add 2 kN) the brake is seen. */
static void blend(params_t *p)
{
    p->estimator_brake_blending = 1.0;
    p->brake_regen_decel_mps2 = 1.5;
    p->brake_regen_power_w = 60000.0;
}

static void blending_case(void (*tweak)(params_t *), double *grade_err, double *fb_max)
{
    static bench_t b;
    double t0;
    unsigned k;
    bench_init(&b, 1450.0, tweak);
    drive_to(&b, 25.0, 90.0);
    b.brake = EST_BRAKE_PRESSED;
    t0 = b.t;
    *fb_max = 0.0;
    for (k = 0; k < 8000u; k++) {   /* regeneration alone, 60 N m, on a growing uphill */
        b.grade = atan(0.03 * (b.t - t0) / 8.0);
        bench_block(&b, -60.0);
        *fb_max = fmax(*fb_max, b.out.fbrake);
    }
    *grade_err = fabs(b.out.grade - b.grade);
    CHECK(b.v > 5.0);
}

/* Braking with 2 kN of friction on top of regeneration at frac of the force limit (series
 * blending), from 25 m/s down to 8 m/s; tm_k: the blocks' factor of iq per the params' (0:
 * none). The brake force's RMS error per 2 kN from 0.3 s after the press; flags: the last
 * block's status. */
static double limit_case(double frac, double tm_k, uint32_t *flags)
{
    static bench_t b;
    double sq = 0.0, t0, fb_lim;
    unsigned n = 0;
    bench_init(&b, 1450.0, blend);
    drive_to(&b, 25.0, 90.0);
    b.tm_k = tm_k;
    b.brake = EST_BRAKE_PRESSED;
    b.fbrake = 2000.0;
    fb_lim = frac * 1.5 * b.m;
    t0 = b.t;
    while (b.v > 8.0) {
        double tm = -fb_lim * b.p.vehicle_wheel_radius_m / b.p.vehicle_gear_ratio +
                    b.p.motor_viscous_friction_nms * b.v * b.p.vehicle_gear_ratio /
                    b.p.vehicle_wheel_radius_m;
        bench_block(&b, tm);
        if (b.t - t0 > 0.3) {
            sq += (b.out.fbrake - b.fbrake) * (b.out.fbrake - b.fbrake);
            n++;
        }
    }
    CHECK(n > 1000u);
    *flags = b.out.flags;
    return sqrt(sq / n) / b.fbrake;
}

TEST(estimator_brake_blending)
{
    double grade_err, fb_max, fb_rms;
    uint32_t flags;
    blending_case(NULL, &grade_err, &fb_max);   /* no blending: frozen, read as a brake */
    printf("note: regeneration alone, no blending: grade %.2f deg off, brake up to %.0f N\n",
           grade_err / DEG, fb_max);
    CHECK(grade_err > 0.025);
    CHECK(fb_max > 300.0);
    blending_case(blend, &grade_err, &fb_max);
    printf("note: the same with blending: grade %.3f deg off, brake up to %.0f N\n",
           grade_err / DEG, fb_max);
    CHECK(grade_err < 0.3 * DEG);
    CHECK(fb_max == 0.0);
    /* at the regeneration's force limit, the friction brakes on top */
    fb_rms = limit_case(1.0, 0.0, &flags);
    printf("note: at the limit: brake %.1f %% RMS of 2000 N\n", 100.0 * fb_rms);
    CHECK((flags & OBS_ST_BRAKING) != 0u);
    CHECK(fb_rms < 0.08);
}

/* Series blending with a hot magnet (flux 12 % low, the torque's factor of iq 0.88 of the
 * params'): the controller turns the limit's torque request into current at the params' flux,
 * so the friction brakes on top once the regeneration is 0.88 of the limit. The estimator,
 * told the block's factor (est_acc_t tm_k), sees the limit there and the friction behind it;
 * without it (factor 0: the params') the regeneration seems below its limit and the friction
 * is not admitted. */
TEST(estimator_brake_blending_hot_magnet)
{
    uint32_t flags;
    double told = limit_case(0.88, 0.88, &flags), untold = limit_case(0.88, 0.0, &flags);
    printf("note: hot magnet at the limit: brake %.1f %% RMS told the factor, %.1f %% not\n",
           100.0 * told, 100.0 * untold);
    CHECK(told < 0.08);
    CHECK(untold > 0.5);
}

/* The grade under the brake, carried on along its slope: a ramp from 0 to 6 % over 400 m (the
 * built-in hills' steepest change), the pedal pressed halfway up with 2 kN of friction for 30 m.
 * Carried, the grade at the end of the brake and the brake force are far closer to the truth
 * than frozen (grade_carry_m = 0); the carry is bounded by grade_carry_max_m (40 m). */
static void carry_case(void (*tweak)(params_t *), double *grade_err, double *fb_rms)
{
    static bench_t b;
    double x = 0.0, x_brake = 0.0, sq = 0.0;
    unsigned n = 0;
    bench_init(&b, 1450.0, tweak);
    drive_to(&b, 15.0, 90.0);
    while (x < 230.0) {   /* up the ramp to 3.45 % */
        b.grade = atan(0.06 * x / 400.0);
        bench_block(&b, drive_torque(&b));
        x += b.v * 1e-3;
    }
    b.brake = EST_BRAKE_PRESSED;
    b.fbrake = 2000.0;
    x_brake = x;
    while (x < x_brake + 30.0) {
        b.grade = atan(0.06 * x / 400.0);
        bench_block(&b, -40.0);
        x += b.v * 1e-3;
        if (x > x_brake + 3.0) {
            sq += (b.out.fbrake - b.fbrake) * (b.out.fbrake - b.fbrake);
            n++;
        }
    }
    *grade_err = fabs(b.out.grade - b.grade);
    *fb_rms = sqrt(sq / (n > 0 ? n : 1u));
    CHECK(b.v > 3.0 && n > 500u);
}

TEST(estimator_grade_carried_under_the_brake)
{
    double g_frozen, fb_frozen, g_carried, fb_carried;
    carry_case(no_carry, &g_frozen, &fb_frozen);
    carry_case(NULL, &g_carried, &fb_carried);
    printf("note: 30 m of braking up a growing ramp: grade off %.3f deg frozen, %.3f carried; "
           "brake %.0f / %.0f N RMS\n", g_frozen / DEG, g_carried / DEG, fb_frozen, fb_carried);
    CHECK(g_frozen > 0.2 * DEG);             /* 30 m of 0.015 %/m: 0.26 deg */
    CHECK(g_carried < 0.3 * g_frozen);
    CHECK(fb_carried < 0.5 * fb_frozen);
}

/* At rest the brakes hold the car: stopped on a 4 % uphill with the pedal pressed and no torque,
 * the holding force is m g (sin - mu cos) of the true car (from rest_hold_s on, 0 before); a
 * forward drive force within static rolling friction needs no brake; the pedal pressed against
 * a forward drive beyond it holds that excess. */
TEST(estimator_holding_force_at_rest)
{
    static bench_t b;
    const double grade = atan(0.04), g = 9.81, mu = 0.013, rw = 0.43, gr = 8.75;
    double hold, creep, push;
    unsigned k;
    bench_init(&b, 1450.0, NULL);
    b.grade = grade;
    drive_to(&b, 15.0, 90.0);
    b.brake = EST_BRAKE_PRESSED;
    while (b.v > 0.0) {
        bench_block(&b, -120.0);
    }
    for (k = 0; k < 200u; k++) {   /* within rest_hold_s (0.25 s): not yet */
        bench_block(&b, 0.0);
        CHECK(b.out.fbrake == 0.0);
    }
    for (k = 0; k < 1000u; k++) {
        bench_block(&b, 0.0);
    }
    hold = b.m * g * (sin(grade) - mu * cos(grade));
    CHECK_NEAR(b.out.fbrake, hold, 0.05 * hold);
    CHECK((b.out.flags & OBS_ST_BRAKING) != 0u);
    b.brake = EST_BRAKE_RELEASED;   /* a creep torque: grade less half the static friction */
    creep = b.m * g * (sin(grade) - 0.5 * mu) * rw / gr;
    for (k = 0; k < 500u; k++) {
        bench_block(&b, creep);
    }
    CHECK(b.v == 0.0);
    CHECK_NEAR(b.out.fbrake, 0.0, 0.05 * hold);
    b.brake = EST_BRAKE_PRESSED;    /* pushing against the pedal: 500 N beyond the grade and mu */
    push = (b.m * g * (sin(grade) + mu * cos(grade)) + 500.0) * rw / gr;
    b.held = 1;
    for (k = 0; k < 500u; k++) {
        bench_block(&b, push);
    }
    CHECK(b.v == 0.0);
    CHECK_NEAR(b.out.fbrake, 500.0, 0.05 * hold + 0.05 * 500.0);
}

/* Spin: the wheel runs 2 m/s ahead of the car for 1 s (low mu launch). vx coasts on the model
 * and stays with the car; the bit says so; grip back, the bit clears. */
TEST(estimator_wheel_spin)
{
    static bench_t b;
    unsigned k, flagged = 0;
    bench_init(&b, 1450.0, NULL);
    start_rolling(&b, 8.0);
    for (k = 0; k < 1000u; k++) {
        b.wheel_extra = 2.0 * (k < 100u ? k / 100.0 : 1.0);
        bench_block(&b, 100.0);
        flagged += (b.out.flags & OBS_ST_WHEEL_SLIP) != 0u;
        CHECK(fabs(b.out.vx - b.v) < 0.15);
    }
    CHECK(flagged > 900u);
    b.wheel_extra = 0.0;
    for (k = 0; k < 100u; k++) {
        bench_block(&b, 100.0);
    }
    CHECK((b.out.flags & OBS_ST_WHEEL_SLIP) == 0u);
    CHECK(fabs(b.out.vx - b.v) < 0.05);
}

/* The tyre's driving slip (tyre.slip_stiffness 15, peak mu 1.0: the plant's dry road; the
 * bench's wheel turns on its own against the tyre), the car 15 % heavier than the params: a
 * hard launch at 330 N m (the tyre at 82 % of its peak, 7.6 % slip) to 13 m/s, then the
 * weaving drive (8-22 m/s, slips up to about 5 %) for 150 s. vx stays within 0.15 m/s of the
 * car wherever the slip is at most 0.05 (estscore's spin gate), the mass ends within 1.5 %.
 * Measured 0.063 m/s and +0.17 %; without the compensation (the estimator of e13a706, the
 * wheel's speed taken as the car's) 1.04 m/s and -7.0 %. */
static void dry_tyre(params_t *p)
{
    p->tyre_slip_stiffness = 15.0;
    p->tyre_peak_mu = 1.0;
}

TEST(estimator_tyre_slip)
{
    static bench_t b;
    unsigned k;
    double vx_err = 0.0, mass_err, slip_max = 0.0;
    bench_init(&b, 1667.5, dry_tyre);
    for (k = 0; k < 153000u; k++) {
        double tm = k < 4000u ? 330.0 * fmin(1.0, k / 300.0) : drive_torque(&b);
        bench_block(&b, tm);
        slip_max = fmax(slip_max, b.slip);
        if (b.t > 1.0 && fabs(b.slip) <= 0.05) {
            vx_err = fmax(vx_err, fabs(b.out.vx - b.v));
        }
    }
    mass_err = b.out.mass / b.m - 1.0;
    printf("note: tyre slip: vx %.3f m/s off at worst (slip <= 0.05; the launch's %.3f), the "
           "mass %+.2f %% at 153 s\n", vx_err, slip_max, 100.0 * mass_err);
    CHECK(slip_max > 0.07);   /* the launch was hard: the tyre near its peak */
    CHECK(vx_err < 0.15);
    CHECK(fabs(mass_err) < 0.015);
}

/* A launch on ice (the road's peak mu 0.15, the params' tyre the dry road's 1.0) under a
 * traction control as the plant's (the torque capped at (1 + 2 (0.15 - slip) / 0.15) times the
 * tyre's peak force: the slip held at about 0.14), 5 s, then the dry road at 330 N m for 3 s.
 * On the ice the slip is beyond the curve's peak and does not follow from the force: the batch
 * start reads the mass at its bound, which the estimator takes for the spin it is. vx coasts
 * on the model, within 0.15 m/s of the car throughout the ice, and the mass stays the
 * params' (the truth here) within 1.5 % to the end. Measured 0.126 m/s (the model's drift:
 * the rotating parts turn with the spinning wheel, 20 N the model cannot see), 0.00 %; without
 * the spin rule (e13a706: the batch's mass at its bound, vx on the wheel) 0.47 m/s, -8.2 %.
 * Off the ice the wheel is still at 13.7 % slip, so the tyre's force steps with the road's mu
 * (1 039 -> 5 869 N within the block): from the third block on (the first one's sums straddle
 * the step; the firmware publishes a block's results two blocks later) for 1 s, Fx within 2 %
 * of m g of the bench's tyre force, Fzf within the project's 1.5 % of the bench's front axle
 * load (its tyre's Fz = a2 m g / (L + h mu) with Ft = mu Fz, i.e. (a2 m g - h Ft) / L on the
 * flat road), ax within 0.1 m/s^2 rms of the car's. Measured 0.86 %, 0.15 %, 0.015 m/s^2;
 * with the tyre force lagging along the params' curve (1b16f9a) 22.8 %, 4.07 %, 0.288 m/s^2. */
static double tcs_torque(const bench_t *b, double demand)
{
    const params_t *p = &b->p;
    double pk = b->road_mu > 0.0 ? b->road_mu : p->tyre_peak_mu;
    double l = p->vehicle_cg_to_front_axle_m + p->vehicle_cg_to_rear_axle_m;
    double ft = pk * p->vehicle_cg_to_rear_axle_m * b->m * p->vehicle_gravity_m_s2 /
                (l + p->vehicle_cg_height_m * pk);
    double gain = fmax(0.0, 1.0 + 2.0 * (0.15 - b->slip) / 0.15);
    return fmin(demand, gain * ft * p->vehicle_wheel_radius_m /
                        (p->vehicle_gear_ratio * p->vehicle_efficiency));
}

TEST(estimator_spin_on_ice)
{
    static bench_t b;
    unsigned k;
    double vx_err = 0.0, slip_min = 1.0, slip_exit = 0.0, fx_err = 0.0, fz_err = 0.0, ax_sq = 0.0;
    double mg, l;
    bench_init(&b, 1450.0, dry_tyre);
    mg = b.m * b.p.vehicle_gravity_m_s2;
    l = b.p.vehicle_cg_to_front_axle_m + b.p.vehicle_cg_to_rear_axle_m;
    b.road_mu = 0.15;
    for (k = 0; k < 8000u; k++) {
        if (k == 5000u) {
            b.road_mu = 0.0;   /* off the ice */
            slip_exit = b.slip;
        }
        bench_block(&b, tcs_torque(&b, k < 5000u ? 150.0 : 330.0));
        if (b.t > 0.5 && k < 5000u) {
            slip_min = fmin(slip_min, b.slip);
            vx_err = fmax(vx_err, fabs(b.out.vx - b.v));
        }
        if (k >= 5002u && k < 6002u) {
            double fzf = (b.p.vehicle_cg_to_rear_axle_m * mg - b.p.vehicle_cg_height_m * b.ft) /
                         l;
            fx_err = fmax(fx_err, fabs(b.out.fx - b.ft));
            fz_err = fmax(fz_err, fabs(b.out.fzf - fzf));
            ax_sq += (b.out.ax - b.a) * (b.out.ax - b.a);
        }
    }
    printf("note: ice: vx %.3f m/s off at worst on the ice (slip >= %.3f), the mass %+.2f %% "
           "at 8 s\n", vx_err, slip_min, 100.0 * (b.out.mass / b.m - 1.0));
    printf("note: off the ice at slip %.3f: for 1 s Fx %.2f %%, Fzf %.2f %% of m g off at worst, "
           "ax %.3f m/s^2 rms\n", slip_exit, 100.0 * fx_err / mg, 100.0 * fz_err / mg,
           sqrt(ax_sq / 1000.0));
    CHECK(slip_min > 0.1);   /* the wheel spun (beyond the ice's peak, at 0.1) */
    CHECK(vx_err < 0.15);
    CHECK(fabs(b.out.mass / b.m - 1.0) < 0.015);
    CHECK(slip_exit > 0.1);  /* the ice ended under a spinning wheel: the force steps */
    CHECK(fx_err < 0.02 * mg);
    CHECK(fz_err < 0.015 * mg);
    CHECK(sqrt(ax_sq / 1000.0) < 0.1);
}

/* After a launch's spin on ice the wheel grips again on dry road under a moderate drive (100
 * N m through the traction control: 1.8 % slip, well inside the tyre's curve), and the torque
 * the estimator sees is 10 N m off (a model error the coast would integrate): the spin must
 * end and vx fuse the wheel again, within 0.15 m/s of the car from 1 s off the ice on, with
 * WHEEL_SLIP clear by then. Measured: dbef3f4 coasted to the end (WHEEL_SLIP on all 10 000
 * blocks, vx 1.49 m/s off); 1b16f9a fused after 7 blocks (0.11 m/s). */
TEST(estimator_grip_after_spin)
{
    static bench_t b;
    unsigned k, slipping = 0u;
    double vx_err = 0.0;
    bench_init(&b, 1450.0, dry_tyre);
    b.road_mu = 0.15;
    for (k = 0; k < 15000u; k++) {
        if (k == 5000u) {
            b.road_mu = 0.0;   /* off the ice */
            b.tm_bias = 10.0;
        }
        bench_block(&b, tcs_torque(&b, k < 5000u ? 150.0 : 100.0));
        if (k >= 6000u) {
            vx_err = fmax(vx_err, fabs(b.out.vx - b.v));
            slipping += ((b.out.flags & OBS_ST_WHEEL_SLIP) != 0u) ? 1u : 0u;
        }
    }
    printf("note: grip after the spin: vx %.3f m/s off at worst from 1 s off the ice, WHEEL_SLIP "
           "on %u of 9000 blocks, slip %.3f\n", vx_err, slipping, b.slip);
    CHECK(b.slip < 0.03);   /* the wheel grips */
    CHECK(slipping == 0u);
    CHECK(vx_err < 0.15);
}

/* A reset while the car drives at 22.6 m/s (a controller restart): the estimator has no
 * rotor travel yet, so vx starts at the wheel's speed and fuses it from the first block; it
 * must not read the empty travel windows as a stop (dbef3f4: vx 22.6 m/s off, WHEEL_SLIP for
 * the 3 s of coast_max_s). Within 0.15 m/s from the first published block, no WHEEL_SLIP. */
TEST(estimator_reset_while_moving)
{
    static bench_t b;
    unsigned k, slipping = 0u;
    double vx_err = 0.0, v0;
    bench_init(&b, 1450.0, NULL);
    drive_to(&b, 22.6, 40.0);
    v0 = b.v;
    estimator_reset(&b.s, &b.c);
    for (k = 0; k < 4000u; k++) {
        bench_block(&b, drive_torque(&b));
        if (k >= 2u) {
            vx_err = fmax(vx_err, fabs(b.out.vx - b.v));
            slipping += ((b.out.flags & OBS_ST_WHEEL_SLIP) != 0u) ? 1u : 0u;
        }
    }
    printf("note: reset at %.1f m/s: vx %.3f m/s off at worst, WHEEL_SLIP on %u blocks\n", v0,
           vx_err, slipping);
    CHECK(vx_err < 0.15);
    CHECK(slipping == 0u);
}

/* A slow PWM (2 kHz: a block of 20 samples is 10 ms) and a fast rotor: at 33 m/s the rotor
 * turns 1.07 turns a block, beyond the half turn an int32 travel holds (dbef3f4 stored it
 * saturated: vx 33 m/s off at worst). vx within 0.15 m/s of the car up to there. */
static void slow_pwm(params_t *p) { p->sensing_pwm_hz = 2000.0; }

TEST(estimator_slow_pwm_fast_rotor)
{
    static bench_t b;
    unsigned k;
    double vx_err = 0.0;
    bench_init(&b, 1450.0, slow_pwm);
    for (k = 0; k < 6000u; k++) {   /* 60 s: a speed loop up to 33 m/s */
        double tm = 150.0 * (fmin(33.0, 0.8 * b.t) - b.v) + 40.0;
        bench_block(&b, fmax(-300.0, fmin(300.0, tm)));
        if (b.t > 2.0) {
            vx_err = fmax(vx_err, fabs(b.out.vx - b.v));
        }
    }
    printf("note: 2 kHz PWM: vx %.3f m/s off at worst up to %.1f m/s (%.2f rotor turns a "
           "block)\n", vx_err, b.v, b.v * 8.75 / 0.43 * 0.01 / (2.0 * 3.14159265));
    CHECK(b.v > 32.0);
    CHECK(vx_err < 0.15);
}

/* At rest: vx is exactly 0 and STANDSTILL is set; the results before any block are the params'
 * mass, grade and static axle loads. */
TEST(estimator_rest_and_reset)
{
    static bench_t b;
    unsigned k;
    double mg = 1450.0 * 9.81;
    bench_init(&b, 1450.0, NULL);
    CHECK_EQ_INT(b.r.vx_q31, 0);
    CHECK_NEAR(b.r.mass_q31 / 2147483648.0 * b.fs.mass, 1450.0, 0.01);
    CHECK_NEAR(b.r.fzf_q31 / 2147483648.0 * b.fs.fzf, mg * 1.4 / 2.8, 0.1);
    CHECK_NEAR(b.r.fzr_q31 / 2147483648.0 * b.fs.fzr, mg * 1.4 / 2.8, 0.1);
    for (k = 0; k < 1000u; k++) {
        bench_block(&b, 0.0);
    }
    CHECK_EQ_INT(b.r.vx_q31, 0);
    CHECK((b.r.status & OBS_ST_STANDSTILL) != 0u);
}

/* enable = 0: the publish leaves every observer output as it was and gives the params' mass,
 * grade and no brake; the background does nothing. */
static void disable(params_t *p) { p->estimator_enable = 0.0; }

TEST(estimator_disabled_leaves_outputs)
{
    static bench_t b;
    obs_output_t o, want;
    unsigned i;
    bench_init(&b, 1450.0, disable);
    for (i = 0; i < 500u; i++) {
        bench_block(&b, 100.0);
    }
    memset(&o, 0x5a, sizeof o);
    want = o;
    est_publish(&b.r, b.c.est.enable, &o);
    CHECK(memcmp(&o, &want, offsetof(obs_output_t, mass_q31)) == 0);
    CHECK_NEAR(o.mass_q31 / 2147483648.0 * b.fs.mass, 1450.0, 0.01);
    CHECK_EQ_INT(o.grade_q31, 0);
    CHECK_EQ_INT(o.fbrake_q31, 0);
}

/* A refused calibration (calib_accept's NULL, here for a bad CRC): the estimator reads nothing
 * of it, its results are all 0 like the observer's, blocks change nothing, and the publish
 * leaves the outputs alone. */
TEST(estimator_refused_calibration)
{
    static bench_t b;
    est_state_t s;
    est_result_t r;
    est_acc_t acc = { .tm = 12345, .wm = 678, .brake = EST_BRAKE_PRESSED, .theta = 910u };
    obs_output_t o, want;
    bench_init(&b, 1450.0, NULL);
    b.c.crc32 ^= 1u;
    CHECK(calib_accept(&b.c, NULL) == NULL);
    estimator_init(&s, calib_accept(&b.c, NULL));
    estimator_result_reset(calib_accept(&b.c, NULL), &r);
    CHECK_EQ_INT(r.mass_q31, 0);
    CHECK_EQ_INT(r.fzf_q31, 0);
    CHECK_EQ_INT(r.status, 0);
    estimator_block(&s, &b.c, &acc, &r);
    CHECK_EQ_INT(acc.tm, 0);   /* the sum is still cleared for the next block of its parity */
    CHECK_EQ_INT(r.mass_q31, 0);
    estimator_init(&s, NULL);
    estimator_result_reset(NULL, &r);
    CHECK_EQ_INT(r.grade_q31, 0);
    memset(&o, 0x33, sizeof o);
    want = o;
    est_publish(&r, 0u, &o);
    CHECK(memcmp(&o, &want, offsetof(obs_output_t, mass_q31)) == 0);
}

/* A highway drive (HWFET-like): no ripple, the speed weaving gently (+-3 m/s over 20 s), a
 * 15 % payload. The drive force per m0 then differs from its 0.4 s mean by about 0.1-0.15
 * m/s^2 (above rls_excitation_mps2, below the 0.3 of before): that reaches the mass, within
 * 3 % after 300 s. Then a steady cruise up a slow ramp: the torque hardly changes, so the mass
 * holds bit for bit (forgetting only when excited) while the grade follows the ramp. */
static double highway_torque(const bench_t *b, double v_ref)
{
    double ff = (b->m * 9.81 * (sin(b->grade) + 0.013)) * 0.43 / 8.75;
    double tm = ff + 150.0 * (v_ref - b->v);
    return tm > 300.0 ? 300.0 : (tm < -300.0 ? -300.0 : tm);
}

TEST(estimator_gentle_excitation)
{
    static bench_t b;
    int32_t held = 0;
    unsigned k;
    bench_init(&b, 1667.5, NULL);
    for (k = 0; k < 300000u; k++) {
        double v_ref = fmin(22.0, 1.0 * b.t) +   /* a launch at 1 m/s^2, then the weave */
                       (b.t > 30.0 ? 3.0 * sin(2.0 * 3.14159265 * b.t / 20.0) : 0.0);
        bench_block(&b, highway_torque(&b, v_ref));
    }
    CHECK_NEAR(b.out.mass / 1667.5, 1.0, 0.03);
    for (k = 0; k < 80000u; k++) {   /* 20 s to settle at 22 m/s, then 60 s with 0 -> 1 % */
        if (k == 20000u) {
            held = b.r.mass_q31;
        }
        b.grade = k < 20000u ? 0.0 : 0.01 * (double)(k - 20000u) / 60000.0;
        bench_block(&b, highway_torque(&b, 22.0));
    }
    CHECK_EQ_INT(b.r.mass_q31, held);
    CHECK_NEAR(b.out.grade, 0.01, 0.003);
}
