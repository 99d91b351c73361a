/* Scenario synthesis (host_sim/sim/scenario.h). The oracle is the forward model: H2's double
 * reference (ref_closed_forms, ref_vx_step: docs/observer.md steps 3-4) fed with the
 * synthesised id, iq, wm must give back the cycle's acceleration, and its integrated speed the
 * cycle's speed. MTPA is checked against a brute-force search, the currents against a forward
 * Clarke/Park written here from EQUATIONS.md (1), the angle against the speed. */
#include "check.h"
#include "testutil.h"
#include "cycle.h"
#include "params.h"
#include "reference.h"
#include "scenario.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define TWO_PI 6.283185307179586

static int start(scen_t *s, const params_t *p, const cycle_t *c, int mtpa, double noise_a,
                 uint64_t seed)
{
    scen_opts_t o;
    char err[256];
    memset(&o, 0, sizeof o);
    o.mtpa = mtpa;
    o.noise_a = noise_a;
    o.seed = seed;
    if (scen_init(s, p, c, &o, err, sizeof err) != 0) {
        check_fail(__FILE__, __LINE__, "scen_init: %s", err);
        return -1;
    }
    return 0;
}

/* Forward Clarke (two currents) + Park, EQUATIONS.md (1). */
static void park(double ia, double ib, double theta_e, double *id, double *iq)
{
    double al = ia, be = (ia + 2.0 * ib) / sqrt(3.0);
    *id = al * cos(theta_e) + be * sin(theta_e);
    *iq = -al * sin(theta_e) + be * cos(theta_e);
}

typedef struct {
    double ax_err, v_err, tm_err;   /* max |.| where trace and rule agree on moving or resting */
    size_t departures;              /* the trace creeps off, the rule's vx still 0 */
    size_t arrivals;                /* the trace has stopped, the rule's vx a hair above 0 */
    size_t held, held_free;         /* samples at rest; of them, with zero current */
    size_t bad;                     /* samples breaking a rule below */
    size_t n;
} inversion_t;

/* Feed the synthesis back through the reference closed forms and the standstill rule. */
static void invert(const params_t *p, const cycle_t *c, int mtpa, inversion_t *r)
{
    scen_t s;
    scen_sample_t x;
    ref_derived_t d;
    double vx = 0.0;
    memset(r, 0, sizeof *r);
    ref_derive(p, &d);
    if (start(&s, p, c, mtpa, 0.0, 0) != 0) {
        return;
    }
    cycle_eval(c, cycle_start_s(c), &vx, NULL);
    while (scen_next(&s, &x)) {
        est_t e;
        double ax, vx_next;
        ref_closed_forms(p, x.id_A, x.iq_A, x.wm_radps, &e);
        vx_next = ref_vx_step(&d, e.ax, vx, &ax);
        r->v_err = fmax(r->v_err, fabs(vx - x.vx_mps));
        r->tm_err = fmax(r->tm_err, fabs(e.tm - x.tm_Nm));
        if (vx > 0.0 && x.vx_mps == 0.0) {
            /* with no drive force, rolling resistance stops the car within this sample */
            r->arrivals++;
            r->bad += !(vx <= d.r1_mps2 * d.ts_s && vx_next == 0.0);
        } else if (vx == 0.0 && x.vx_mps > 0.0) {
            /* the synthesis used the moving resistance mu m g, the rule takes off the static
             * mu m g cos(phi): they differ by r1 - r0 (0 on a level road) */
            r->departures++;
            r->bad += !(fabs(ax - x.ax_mps2) <= d.r1_mps2 - d.r0_mps2 + 1e-12);
        } else {
            r->ax_err = fmax(r->ax_err, fabs(ax - x.ax_mps2));
        }
        if (x.vx_mps == 0.0 && x.ax_mps2 == 0.0 && vx == 0.0) {
            r->held++;
            r->held_free += x.iq_A == 0.0 && x.id_A == 0.0;
            r->bad += !(ax == 0.0 && vx_next == 0.0);
        }
        vx = vx_next;
        r->n++;
    }
}

/* Level road, a grade static friction holds (tan phi = 0.01 < mu_x = 0.013) and a steeper one
 * (0.05: the synthesis holds the car with the motor): each standstill branch of the rule. */
TEST(scenario_inverts_model_builtin)
{
    static const double grades_rad[] = { 0.0, 0.01, 0.05 };
    params_t p;
    cycle_t c;
    inversion_t r;
    size_t g;
    if (cycle_builtin(&c) != 0) {
        check_fail(__FILE__, __LINE__, "cycle_builtin");
        return;
    }
    for (g = 0; g < sizeof grades_rad / sizeof grades_rad[0]; g++) {
        params_defaults(&p);
        p.sensing_pwm_hz = 2000.0;   /* a tenth of the real rate keeps the test short */
        p.vehicle_road_angle_rad = grades_rad[g];
        invert(&p, &c, 0, &r);
        printf("note: builtin @2 kHz, id=0, grade %.2f rad: max|ax err| %.3g m/s^2, max|v err| %.3g "
               "m/s, departures %zu, arrivals %zu, held %zu (%zu without current) of %zu\n",
               grades_rad[g], r.ax_err, r.v_err, r.departures, r.arrivals, r.held, r.held_free,
               r.n);
        CHECK_EQ_INT(r.n, (size_t)(cycle_end_s(&c) * 2000.0) + 1);
        CHECK_EQ_INT(r.bad, 0);
        /* ax: the same algebra forwards and backwards; rounding only */
        CHECK(r.ax_err <= 1e-12);
        CHECK(r.tm_err <= 1e-9);
        /* v: the rule integrates ax by the rectangle rule; its error against the exact integral
         * is bounded by Ts * max|a| = 0.5 ms * 2 m/s^2 = 1e-3 m/s and does not grow with time */
        CHECK(r.v_err <= 1e-3);
        CHECK(r.departures <= 5 && r.arrivals <= 5);   /* a sample at most at each of 4 stops */
        CHECK(r.held > 8 * 2000);                       /* the idles: > 1 s each */
        /* no current at rest unless the grade is beyond what friction holds (tan phi > mu) */
        if (tan(grades_rad[g]) <= p.vehicle_rolling_resistance) {
            CHECK_EQ_INT(r.held_free, r.held);
        } else {
            CHECK_EQ_INT(r.held_free, 0);
        }
    }
    cycle_free(&c);
}

TEST(scenario_inverts_model_us06_mtpa)
{
    params_t p;
    cycle_t c;
    inversion_t r;
    params_defaults(&p);
    p.sensing_pwm_hz = 1000.0;
    if (test_load_cycle("us06_mps.csv", &c) != 0) {
        return;
    }
    invert(&p, &c, 1, &r);
    printf("note: us06 @1 kHz, MTPA: max|ax err| %.3g m/s^2, max|v err| %.3g m/s, departures %zu, "
           "arrivals %zu\n", r.ax_err, r.v_err, r.departures, r.arrivals);
    CHECK_EQ_INT(r.bad, 0);
    CHECK(r.ax_err <= 1e-12);
    CHECK(r.tm_err <= 1e-9);
    CHECK(r.v_err <= 1e-3 * 4.0);   /* Ts * max|a|, US06 reaches ~4 m/s^2 */
    CHECK(r.departures <= 10 && r.arrivals <= 10);
    cycle_free(&c);
}

/* The force for each branch of the standstill rule, checked through the reference: the
 * rule, started from the trace's own speed, applies exactly the acceleration asked for (a car
 * at rest cannot brake further: it stays, ax = 0). Uphill and downhill, level and steep. */
TEST(scenario_force_standstill_rule)
{
    static const double v_mps[] = { 0.0, 1e-3, 10.0, 30.0 };
    static const double a_mps2[] = { -2.0, -0.05, 0.0, 0.05, 0.5, 2.0 };
    static const double phi_rad[] = { 0.0, 0.01, -0.01, 0.05, -0.05 };
    size_t i, j, k, bad = 0;
    for (k = 0; k < sizeof phi_rad / sizeof phi_rad[0]; k++) {
        params_t p;
        scen_model_t m;
        ref_derived_t d;
        params_defaults(&p);
        p.vehicle_road_angle_rad = phi_rad[k];
        scen_model(&p, &m);
        ref_derive(&p, &d);
        for (i = 0; i < sizeof v_mps / sizeof v_mps[0]; i++) {
            for (j = 0; j < sizeof a_mps2 / sizeof a_mps2[0]; j++) {
                double v = v_mps[i], a = a_mps2[j], id, iq, ax, want;
                est_t e;
                double tm = scen_force_n(&m, v, a) * m.tm_per_fx_m;
                scen_dq_for_torque(&p, 0, tm, &id, &iq);
                ref_closed_forms(&p, id, iq, v * p.vehicle_gear_ratio / p.vehicle_wheel_radius_m, &e);
                (void)ref_vx_step(&d, e.ax, v, &ax);
                want = (v == 0.0 && a <= 0.0) ? 0.0 : a;
                if (fabs(ax - want) > 1e-12) {
                    bad++;
                    printf("note: phi %g v %g a %g: rule gives %.9g\n", phi_rad[k], v, a, ax);
                }
            }
        }
    }
    CHECK_EQ_INT(bad, 0);
}

/* MTPA: the torque asked for, and the least current that gives it (brute force over id on the
 * constant-torque curve iq = Psi / (lf + (Ld - Lq) id)); the brief's closed form for id. */
TEST(scenario_mtpa_minimal_current)
{
    static const double torques[] = { -320.0, -150.0, -20.0, 0.5, 40.0, 120.0, 250.0, 400.0 };
    params_t p;
    size_t k;
    params_defaults(&p);
    for (k = 0; k < sizeof torques / sizeof torques[0]; k++) {
        double tm = torques[k], id, iq, id0, iq0, lf = p.motor_flux_wb;
        double dl = p.motor_lq_h - p.motor_ld_h, kt = 3.0 * p.motor_poles / 4.0, best = 1e300;
        double psi = tm / kt, x;
        scen_dq_for_torque(&p, 1, tm, &id, &iq);
        scen_dq_for_torque(&p, 0, tm, &id0, &iq0);
        CHECK_NEAR(kt * (lf * iq + (p.motor_ld_h - p.motor_lq_h) * id * iq), tm,
                   1e-12 * fabs(tm) + 1e-12);
        CHECK_NEAR(id0, 0.0, 0.0);
        CHECK_NEAR(kt * lf * iq0, tm, 1e-12 * fabs(tm));
        CHECK_NEAR(id, lf / (2.0 * dl) - sqrt(lf * lf / (4.0 * dl * dl) + iq * iq), 1e-9);
        for (x = -1500.0; x <= 0.0; x += 0.01) {
            double q = psi / (lf + (p.motor_ld_h - p.motor_lq_h) * x);
            best = fmin(best, sqrt(x * x + q * q));
        }
        /* the grid can only miss the minimum (|i| is flat there: a 0.01 A step costs < 1e-4 A) */
        CHECK(hypot(id, iq) <= best + 1e-9 * best);
        CHECK(best - hypot(id, iq) <= 1e-4);
        CHECK(hypot(id, iq) < hypot(id0, iq0));   /* reluctance torque helps (Lq > Ld) */
    }
    /* no saliency: MTPA is id = 0; inverse saliency: refused */
    {
        double id, iq;
        scen_t s;
        scen_opts_t o;
        cycle_t c;
        char err[256];
        static const double t[] = { 0, 1 }, v[] = { 0, 1 };
        p.motor_lq_h = p.motor_ld_h;
        scen_dq_for_torque(&p, 1, 100.0, &id, &iq);
        CHECK_NEAR(id, 0.0, 0.0);
        CHECK_NEAR(iq, 100.0 / (6.0 * p.motor_flux_wb), 1e-12);
        p.motor_lq_h = 0.5 * p.motor_ld_h;
        memset(&o, 0, sizeof o);
        o.mtpa = 1;
        if (cycle_from_samples(&c, t, v, 2, err, sizeof err) == 0) {
            CHECK(scen_init(&s, &p, &c, &o, err, sizeof err) != 0);
            CHECK(strncmp(err, "motor.lq_h: ", 12) == 0);
            cycle_free(&c);
        }
    }
}

/* The three currents are balanced, Park at theta_e = (P/2) theta_m gives back id and iq, and
 * the amplitude-invariant magnitude matches. */
TEST(scenario_currents_balanced)
{
    params_t p;
    cycle_t c;
    scen_t s;
    scen_sample_t x;
    double sum_err = 0.0, dq_err = 0.0, mag_err = 0.0;
    params_defaults(&p);
    p.sensing_pwm_hz = 1000.0;
    if (cycle_builtin(&c) != 0 || start(&s, &p, &c, 1, 0.0, 0) != 0) {
        return;
    }
    while (scen_next(&s, &x)) {
        double id, iq, te = p.motor_poles / 2.0 * x.theta_m_rad;
        double mag2 = 2.0 / 3.0 * (x.ia_A * x.ia_A + x.ib_A * x.ib_A + x.ic_A * x.ic_A);
        park(x.ia_A, x.ib_A, te, &id, &iq);
        sum_err = fmax(sum_err, fabs(x.ia_A + x.ib_A + x.ic_A));
        dq_err = fmax(dq_err, fmax(fabs(id - x.id_A), fabs(iq - x.iq_A)));
        mag_err = fmax(mag_err, fabs(sqrt(mag2) - hypot(x.id_A, x.iq_A)));
    }
    /* rounding only: currents are a few hundred A, so 1e-9 A is ~1e4 ulp; theta_e = P/2 theta_m
     * in the test is rounded differently from the synthesis' turn fraction (~1e-12 rad) */
    CHECK(sum_err <= 1e-9);
    CHECK(dq_err <= 1e-8);
    CHECK(mag_err <= 1e-9);
    cycle_free(&c);
}

/* The angle advances by the trapezoid integral of wm each period; over UDDS it turns
 * G/Rw * 11990 m in all (PROVENANCE.md distance, 1 m resolution). */
TEST(scenario_angle_consistent_with_speed)
{
    params_t p;
    cycle_t c;
    scen_t s;
    scen_sample_t x;
    double prev_th = 0.0, prev_w = 0.0, total = 0.0, step_err = 0.0, ts;
    int first = 1;
    params_defaults(&p);
    p.sensing_pwm_hz = 1000.0;
    ts = 1.0 / p.sensing_pwm_hz;
    if (test_load_cycle("udds_mps.csv", &c) != 0 || start(&s, &p, &c, 0, 0.0, 0) != 0) {
        return;
    }
    while (scen_next(&s, &x)) {
        CHECK(x.theta_m_rad >= 0.0 && x.theta_m_rad < TWO_PI);
        CHECK_NEAR(x.wm_radps, x.vx_mps * p.vehicle_gear_ratio / p.vehicle_wheel_radius_m, 1e-12);
        if (!first) {
            double d = x.theta_m_rad - prev_th;
            d -= TWO_PI * floor(d / TWO_PI + 0.5);   /* wrap to [-pi, pi) */
            total += d;
            /* trapezoid error Ts^3/12 |wm''|, wm'' = G/Rw * jerk (< 20 m/s^3 here): < 4e-8 rad */
            step_err = fmax(step_err, fabs(d - 0.5 * (x.wm_radps + prev_w) * ts));
        }
        first = 0;
        prev_th = x.theta_m_rad;
        prev_w = x.wm_radps;
    }
    printf("note: udds angle: max step error %.3g rad, total %.6g rad\n", step_err, total);
    CHECK(step_err <= 1e-7);
    CHECK_NEAR(total, 11990.0 * p.vehicle_gear_ratio / p.vehicle_wheel_radius_m,
               0.5 * p.vehicle_gear_ratio / p.vehicle_wheel_radius_m);
    cycle_free(&c);
}

/* Noise: zero mean, the RMS asked for, independent phases, reproducible from the seed. */
TEST(scenario_noise)
{
    params_t p;
    cycle_t c;
    scen_t clean, noisy, again, other;
    scen_sample_t a, b, b2, b3;
    double sum[3] = { 0, 0, 0 }, sq[3] = { 0, 0, 0 }, cross = 0.0, amp = 5.0;
    size_t n = 0, same = 0, differs = 0, k;
    params_defaults(&p);
    p.sensing_pwm_hz = 1000.0;
    if (cycle_builtin(&c) != 0 || start(&clean, &p, &c, 0, 0.0, 0) != 0 ||
        start(&noisy, &p, &c, 0, amp, 42) != 0 || start(&again, &p, &c, 0, amp, 42) != 0 ||
        start(&other, &p, &c, 0, amp, 43) != 0) {
        return;
    }
    while (scen_next(&clean, &a) && scen_next(&noisy, &b) && scen_next(&again, &b2) &&
           scen_next(&other, &b3)) {
        double e[3];
        e[0] = b.ia_A - a.ia_A;
        e[1] = b.ib_A - a.ib_A;
        e[2] = b.ic_A - a.ic_A;
        for (k = 0; k < 3; k++) {
            sum[k] += e[k];
            sq[k] += e[k] * e[k];
        }
        cross += e[0] * e[1];
        same += b.ia_A == b2.ia_A && b.ib_A == b2.ib_A && b.ic_A == b2.ic_A;
        differs += b.ia_A != b3.ia_A;
        CHECK(b.id_A == a.id_A && b.iq_A == a.iq_A && b.theta_m_rad == a.theta_m_rad);
        n++;
    }
    for (k = 0; k < 3; k++) {
        double mean = sum[k] / (double)n, rms = sqrt(sq[k] / (double)n);
        /* n ~ 3e5: the mean's sigma is amp/sqrt(n) ~ 0.009 A (5 sigma: 0.046 A); the RMS
         * estimate's relative sigma is 1/sqrt(2n) ~ 0.13 % (5 sigma: 0.7 %) */
        CHECK_NEAR(mean, 0.0, 5.0 * amp / sqrt((double)n));
        CHECK_NEAR(rms, amp, 5.0 * amp / sqrt(2.0 * (double)n));
    }
    /* correlation of two phases: sigma 1/sqrt(n) */
    CHECK_NEAR(cross / (double)n / (amp * amp), 0.0, 5.0 / sqrt((double)n));
    CHECK_EQ_INT(same, n);
    CHECK(differs > n - n / 100);
    cycle_free(&c);
}

/* Beyond the envelope: flagged from the first sample that needs it, the measured currents
 * clamped at +-I_fs, the truth left as asked. */
TEST(scenario_envelope_flags)
{
    params_t p;
    cycle_t c;
    scen_t s;
    scen_sample_t x;
    size_t over_i = 0, over_w = 0, wrong = 0;
    params_defaults(&p);
    p.sensing_pwm_hz = 1000.0;
    p.sensing_current_full_scale_a = 200.0;
    p.sensing_max_speed_radps = 500.0;
    if (cycle_builtin(&c) != 0 || start(&s, &p, &c, 0, 0.0, 0) != 0) {
        return;
    }
    while (scen_next(&s, &x)) {
        double ia, ib, ic, te = p.motor_poles / 2.0 * x.theta_m_rad, peak;
        ia = x.id_A * cos(te) - x.iq_A * sin(te);   /* the unclamped phase currents, from truth */
        ib = x.id_A * cos(te - TWO_PI / 3.0) - x.iq_A * sin(te - TWO_PI / 3.0);
        ic = x.id_A * cos(te + TWO_PI / 3.0) - x.iq_A * sin(te + TWO_PI / 3.0);
        peak = fmax(fabs(ia), fmax(fabs(ib), fabs(ic)));
        if (peak > 200.0 + 1e-6 || peak < 200.0 - 1e-6) {
            wrong += ((x.flags & SCEN_I_OVER) != 0) != (peak > 200.0);
        }
        wrong += ((x.flags & SCEN_SPEED_OVER) != 0) != (x.wm_radps > 500.0);
        CHECK(fabs(x.ia_A) <= 200.0 && fabs(x.ib_A) <= 200.0 && fabs(x.ic_A) <= 200.0);
        over_i += (x.flags & SCEN_I_OVER) != 0;
        over_w += (x.flags & SCEN_SPEED_OVER) != 0;
    }
    CHECK_EQ_INT(wrong, 0);
    CHECK(over_i > 0);
    CHECK(over_w > 0);   /* 30 m/s is 610 rad/s */
    cycle_free(&c);
}
