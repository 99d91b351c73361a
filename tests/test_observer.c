/* The observer core end to end: calibration checks, the closed forms against a double
 * evaluation of EQUATIONS.md written here, the angle-tracking PLL against a double PLL of
 * docs/observer.md written here, the standstill rule, the vx integrator, and a few seconds
 * against H2's reference observer (host_sim/model/reference.c). Tolerances are stated in LSB of the
 * signal's format or in % of its full scale, each with its reason. */
#include "check.h"
#include "calibgen.h"
#include "crc32.h"
#include "observer.h"
#include "reference.h"

#include <math.h>
#include <string.h>

#define TWO_PI 6.283185307179586
#define SQRT3 1.7320508075688772
#define Q31_FS 2147483648.0

/* ---- rig: params -> calibration -> observer, samples in SI ---------------------------------- */

typedef struct {
    params_t p;
    obs_calib_t c;
    obs_scales_t fs;
    obs_state_t s;
    obs_output_t o;     /* the last output */
    est_t e;            /* the same in SI */
    double theta_cnt;   /* the mechanical angle as a real count, for ramps */
} rig_t;

static void rig_calib(rig_t *r)
{
    char err[256];
    int rc = calibgen_build(&r->p, &r->c, &r->fs, err, sizeof err);
    CHECK_EQ_INT(rc, 0);
    if (rc != 0) {
        printf("  calibgen: %s\n", err);
    }
    observer_init(&r->s, calib_accept(&r->c, NULL));
    r->theta_cnt = 0.0;
}

static void rig_init(rig_t *r)
{
    params_defaults(&r->p);
    rig_calib(r);
}

static uint16_t count_of(const rig_t *r, double i_a)
{
    double half = ldexp(1.0, (int)r->p.sensing_adc_bits - 1);
    double k = floor(i_a / r->p.sensing_current_full_scale_a * half + half + 0.5);
    return (uint16_t)fmin(fmax(k, 0.0), 2.0 * half - 1.0);
}

static uint16_t angle_count(const rig_t *r)
{
    double turn = ldexp(1.0, (int)r->p.sensing_angle_bits);
    return (uint16_t)(floor(r->theta_cnt) - turn * floor(floor(r->theta_cnt) / turn));
}

/* One sample: currents given as (id, iq) in the rotor frame at the sensor's electrical angle,
 * the angle advanced by w_radps (mechanical) first. */
static void rig_step_dq(rig_t *r, double id, double iq, double w_radps)
{
    obs_sample_t in;
    double turn = ldexp(1.0, (int)r->p.sensing_angle_bits), te, al, be;
    r->theta_cnt += w_radps / r->p.sensing_pwm_hz / TWO_PI * turn;
    in.theta_cnt = angle_count(r);
    te = TWO_PI * fmod((in.theta_cnt + 0.5) * floor(r->p.motor_poles / 2.0), turn) / turn;
    al = id * cos(te) - iq * sin(te);
    be = id * sin(te) + iq * cos(te);
    in.ia_cnt = count_of(r, al);
    in.ib_cnt = count_of(r, -0.5 * al + SQRT3 / 2.0 * be);
    in.ic_cnt = count_of(r, -0.5 * al - SQRT3 / 2.0 * be);
    in.three_phase = 0;
    observer_step(&r->s, &r->c, &in, &r->o);
    calibgen_to_si(&r->o, &r->fs, &r->e);
}

static double lsb(double fs) { return fs / Q31_FS; }

/* ---- EQUATIONS.md, in double, written from the sheet ---------------------------------------- */

typedef struct {
    double tm, ww, dwm, tw, tas, fx, fzf, fzr, a_cf, r1, r0, m_eff;
} eq_t;

/* (6), (12), (18)-(22), (24), with W = wm |wm| (docs/observer.md step 3). */
static void eq_closed_forms(const params_t *p, double id, double iq, double wm, eq_t *q)
{
    const double m = p->vehicle_mass_kg, g = p->vehicle_gravity_m_s2, rw = p->vehicle_wheel_radius_m;
    const double gr = p->vehicle_gear_ratio, eta = p->vehicle_efficiency, P = p->motor_poles;
    const double jt = p->vehicle_inertia_total_kgm2, jw = p->vehicle_wheel_inertia_kgm2;
    const double jas = p->vehicle_axle_inertia_kgm2, phi = p->vehicle_road_angle_rad;
    const double a1 = p->vehicle_cg_to_front_axle_m, a2 = p->vehicle_cg_to_rear_axle_m;
    const double h = p->vehicle_cg_height_m, mu = p->vehicle_rolling_resistance;
    const double kair = 0.5 * p->vehicle_drag_coefficient * p->vehicle_air_density_kg_m3 *
                        p->vehicle_frontal_area_m2;
    const double jstar = jt - jw / gr, dm = jt * gr * m / (m * rw * rw - jw), M = m + dm;
    const double psi = p->motor_flux_wb * iq + (p->motor_ld_h - p->motor_lq_h) * id * iq;
    const double W = wm * fabs(wm), res = m * g * (sin(phi) + mu);
    q->tm = 3.0 * P / 4.0 * psi;                                                    /* (6) */
    q->dwm = gr / (rw * M) * (gr * eta / rw * q->tm - res - kair * (rw / gr) * (rw / gr) * W);  /* (18) */
    q->tw = gr * eta * q->tm - jstar * q->dwm;                                      /* (12) */
    q->tas = 3.0 * P * gr * eta / 4.0 * (1.0 + (jas - jstar * gr) / (rw * rw * M)) * psi +
             kair * rw * (jstar * gr - jas) / (gr * gr * M) * W +
             m * g * (jstar * gr - jas) * (sin(phi) + mu) / (rw * M);               /* (19) */
    q->fx = 3.0 * P * gr * eta / (4.0 * rw) * (1.0 - jt * gr / (rw * rw * M)) * psi +
            jt * kair / (gr * M) * W + m * g * jt * gr * (sin(phi) + mu) / (rw * rw * M);  /* (20) */
    q->fzf = (a2 * m * g * cos(phi) - h * q->fx) / (a1 + a2);                      /* (21) */
    q->fzr = (a1 * m * g * cos(phi) + h * q->fx) / (a1 + a2);                      /* (22) */
    q->a_cf = (3.0 * P * gr * eta / (4.0 * rw) * psi - kair * rw * rw / (gr * gr) * W - res) / M;  /* (24) */
    q->ww = wm / gr;
    q->r1 = mu * m * g / M;                /* docs/observer.md step 4 */
    q->r0 = mu * m * g * cos(phi) / M;
    q->m_eff = M;
}

/* The standstill rule of docs/observer.md step 4: ax from a_cf and the speed before. */
static double eq_ax(const eq_t *q, double vx)
{
    double a_free;
    if (vx > 0.0) {
        return q->a_cf;
    }
    if (vx < 0.0) {
        return q->a_cf + 2.0 * q->r1;
    }
    a_free = q->a_cf + q->r1;
    return a_free > q->r0 ? a_free - q->r0 : (a_free < -q->r0 ? a_free + q->r0 : 0.0);
}

/* Every closed-form output against EQUATIONS.md evaluated on the observer's own id, iq, wm
 * (ax is a_cf of (24), docs/observer.md step 4). Tolerance 24 LSB of each Q31 output: every
 * factor is rounded to 2^-31 of its full scale (<= 1 LSB per term), every stage truncates to a
 * multiple of 4 LSB, and Fzf sits three stages down (a_cf -> Fx -> Fzf); W is rounded to 2 LSB
 * of FS(wm)^2 and Tm to 5 LSB. And the step of vx is the standstill rule's acceleration times
 * Ts, or the stop: to 3 LSB of vx (two truncated readings, and vx_k rounded to < 2^-15 of a
 * step). Returns the worst error in LSB. */
static double check_closed_forms(const rig_t *r, double vx_before)
{
    eq_t q;
    double worst = 0.0, tol = 24.0;
    eq_closed_forms(&r->p, r->e.id, r->e.iq, r->e.wm, &q);
#define CMP(name, want)                                                                      \
    do {                                                                                     \
        double d_ = fabs(r->e.name - (want)) / lsb(r->fs.name);                            \
        worst = fmax(worst, d_);                                                             \
        if (d_ > tol) {                                                                      \
            CHECK_NEAR(r->e.name, want, tol * lsb(r->fs.name));                            \
        }                                                                                    \
    } while (0)
    CMP(tm, q.tm);
    CMP(ww, q.ww);
    CMP(dwm, q.dwm);
    CMP(tw, q.tw);
    CMP(tas, q.tas);
    CMP(fx, q.fx);
    CMP(fzf, q.fzf);
    CMP(fzr, q.fzr);
    CMP(ax, q.a_cf);
#undef CMP
    {
        double ts = 1.0 / r->p.sensing_pwm_hz, v = vx_before + eq_ax(&q, vx_before) * ts;
        if ((vx_before > 0.0 && v < 0.0) || (vx_before < 0.0 && v > 0.0)) {
            v = 0.0;
        }
        if (fabs(r->e.vx - v) > 3.0 * lsb(r->fs.vx)) {
            CHECK_NEAR(r->e.vx, v, 3.0 * lsb(r->fs.vx));
        }
    }
    return worst;
}

/* ---- calibration integrity ------------------------------------------------------------------ */

TEST(crc32_check_value)
{
    CHECK_EQ_INT(crc32_ieee("123456789", 9u), 0xCBF43926u);
    CHECK_EQ_INT(crc32_ieee("", 0u), 0u);
    CHECK_EQ_INT(crc32_ieee("a", 1u), 0xE8B7BE43u);
}

static int all_zero_but_status(const obs_output_t *o)
{
    obs_output_t z;
    memset(&z, 0, sizeof z);
    z.status = o->status;
    return memcmp(&z, o, sizeof z) == 0;
}

TEST(observer_refuses_bad_calibration)
{
    rig_t r;
    obs_calib_t bad;
    obs_sample_t in = { .ia_cnt = 3000, .ib_cnt = 1000, .ic_cnt = 2048, .theta_cnt = 77, .three_phase = 0 };
    obs_output_t o;
    rig_init(&r);
    observer_step(&r.s, &r.c, &in, &o);
    CHECK((o.status & OBS_ST_CALIB_INVALID) == 0);
    CHECK(o.iq_q15 != 0);
    /* wrong version, wrong size, a flipped bit, no calibration at all */
    bad = r.c;
    bad.version++;
    observer_init(&r.s, calib_accept(&bad, NULL));
    observer_step(&r.s, &bad, &in, &o);
    CHECK(o.status == OBS_ST_CALIB_INVALID && all_zero_but_status(&o));
    bad = r.c;
    bad.size--;
    observer_init(&r.s, calib_accept(&bad, NULL));
    observer_step(&r.s, &bad, &in, &o);
    CHECK(o.status == OBS_ST_CALIB_INVALID && all_zero_but_status(&o));
    bad = r.c;
    bad.pll_kp ^= 1 << 7;
    observer_init(&r.s, calib_accept(&bad, NULL));
    observer_step(&r.s, &bad, &in, &o);
    CHECK(o.status == OBS_ST_CALIB_INVALID && all_zero_but_status(&o));
    observer_init(&r.s, calib_accept(NULL, NULL));
    observer_step(&r.s, NULL, &in, &o);
    CHECK(o.status == OBS_ST_CALIB_INVALID && all_zero_but_status(&o));
    /* a good calibration, but not the one init checked */
    observer_init(&r.s, calib_accept(&r.c, NULL));
    bad = r.c;
    observer_step(&r.s, &bad, &in, &o);
    CHECK(o.status == OBS_ST_CALIB_INVALID && all_zero_but_status(&o));
    observer_step(&r.s, &r.c, &in, &o);
    CHECK((o.status & OBS_ST_CALIB_INVALID) == 0);
}

/* ---- closed forms and loads ------------------------------------------------------------------ */

/* Spin up, drive forward, then random currents at speed: every output, every sample, against
 * EQUATIONS.md; and Fzf + Fzr = m g cos(phi) to 1 LSB (Fzr is fz_sum - Fzf exactly, fz_sum is
 * m g cos(phi) rounded to 0.5 LSB). */
TEST(observer_closed_forms_match_equations)
{
    rig_t r;
    unsigned k, x = 99u;
    double worst = 0.0, worst_fz = 0.0, mgc;
    rig_init(&r);
    mgc = r.p.vehicle_mass_kg * r.p.vehicle_gravity_m_s2 * cos(r.p.vehicle_road_angle_rad);
    for (k = 0; k < 60000u; k++) {
        double vx_before = r.e.vx, w = k < 20000u ? 0.02 * k : 400.0, id, iq;
        if (k < 20000u) {
            id = -100.0;
            iq = 500.0;
        } else {
            x = x * 1103515245u + 12345u;
            id = -600.0 + 900.0 * ((x >> 8) & 0xFFFFu) / 65536.0;
            x = x * 1103515245u + 12345u;
            iq = -300.0 + 1000.0 * ((x >> 8) & 0xFFFFu) / 65536.0;
        }
        rig_step_dq(&r, id, iq, w);
        if (k > 0u) {
            worst = fmax(worst, check_closed_forms(&r, vx_before));
        }
        worst_fz = fmax(worst_fz, fabs(r.e.fzf + r.e.fzr - mgc) / lsb(r.fs.fzf));
    }
    CHECK(r.e.vx > 1.0);   /* the run did move forward: ax took the vx > 0 branch */
    CHECK(worst_fz <= 1.0);
    printf("note: closed forms max error %.1f LSB of Q31; |Fzf + Fzr - m g cos phi| <= %.2f LSB\n",
           worst, worst_fz);
}

/* The same at the corners of the envelope, for several parameter sets (full-scale currents of
 * both signs in both axes, speeds near +-max_speed, extreme poles, grades, saliency, sampling
 * rates): an overflow anywhere would show as an error of a whole full scale (and UBSan would
 * stop the sanitizer build at a signed overflow). */
TEST(observer_no_overflow_at_envelope_corners)
{
    static const struct { const char *what; int key; double v; } sets[] = {
        { "defaults", 0, 0.0 }, { "2 poles", 1, 2.0 }, { "64 poles", 1, 64.0 },
        { "uphill", 2, 0.5 }, { "downhill", 2, -0.5 }, { "salient", 3, 1e-3 },
        { "pwm 1 kHz", 4, 1000.0 }, { "pwm 100 kHz", 4, 100000.0 }, { "wheel inertia", 5, 2.0 },
        { "16-bit sensors", 6, 16.0 }, { "heavy truck", 7, 40000.0 },
    };
    size_t i;
    for (i = 0; i < sizeof sets / sizeof sets[0]; i++) {
        rig_t r;
        unsigned k, corner;
        double worst = 0.0;
        params_defaults(&r.p);
        switch (sets[i].key) {
        case 1: r.p.motor_poles = sets[i].v; break;
        case 2: r.p.vehicle_road_angle_rad = sets[i].v; break;
        case 3: r.p.motor_lq_h = sets[i].v; break;
        case 4:   /* at 1 kHz the default 50 Hz loop is too fast for the sampling (Kp Ts < 0.5) */
            r.p.sensing_pwm_hz = sets[i].v;
            r.p.observer_speed_bandwidth_hz = sets[i].v < 2000.0 ? 20.0 : 50.0;
            break;
        case 5: r.p.vehicle_wheel_inertia_kgm2 = sets[i].v; r.p.vehicle_axle_inertia_kgm2 = 1.0; break;
        case 6: r.p.sensing_adc_bits = sets[i].v; r.p.sensing_angle_bits = sets[i].v; break;
        case 7: r.p.vehicle_mass_kg = sets[i].v; break;
        default: break;
        }
        rig_calib(&r);
        for (corner = 0; corner < 8u; corner++) {
            double sw = (corner & 1u) ? 1.0 : -1.0, sd = (corner & 2u) ? 1.0 : -1.0;
            double sq = (corner & 4u) ? 1.0 : -1.0, i_fs = r.p.sensing_current_full_scale_a;
            double wmax = r.p.sensing_max_speed_radps;
            unsigned ramp = (unsigned)r.p.sensing_pwm_hz;
            observer_reset(&r.s);
            /* ramp the speed to 0.98 max in 1 s (the PLL follows: its lag, alpha / wn^2, stays
             * below the jump threshold), then hold with full currents */
            for (k = 0; k < ramp + 2000u; k++) {
                double w = sw * 0.98 * wmax * fmin(1.0, (double)k / (double)ramp), vx_before = r.e.vx;
                if (k < ramp) {
                    rig_step_dq(&r, sd * 0.2 * i_fs, sq * 0.2 * i_fs, w);
                } else {   /* |id| = |iq| = FS: phase currents beyond the ADC, Park saturates */
                    rig_step_dq(&r, sd * i_fs, sq * i_fs, w);
                    worst = fmax(worst, check_closed_forms(&r, vx_before));
                }
            }
            CHECK_NEAR(r.e.wm, sw * 0.98 * wmax, 0.01 * wmax);
        }
        if (worst > 24.0 || check_failures > 0) {
            printf("  set %s: worst %.1f LSB\n", sets[i].what, worst);
        }
    }
}

/* ---- the angle-tracking PLL -------------------------------------------------------------- */

/* docs/observer.md step 2 in double, independent of firmware/. With seeding = 0 it is the
 * start the observer had before the two-sample seeding (theta_hat = theta_m and xi = 0 on the
 * first sample, then tracking; a re-lock kept predicting), for the comparison at rest. */
typedef struct {
    int seeding;
    int start;          /* samples of a start still to come: 2 (the first), 1 (the second), 0 */
    unsigned jumps;
    double th, xi, w, kp, ki, ts, wmax, ejump, still, lsb;
    uint32_t flags;
} pll_t;

static void pll_init(pll_t *q, const params_t *p)
{
    double wn = TWO_PI * p->observer_speed_bandwidth_hz;
    memset(q, 0, sizeof *q);
    q->seeding = 1;
    q->start = 2;
    q->kp = 2.0 * p->observer_speed_damping * wn;
    q->ki = wn * wn;
    q->ts = 1.0 / p->sensing_pwm_hz;
    q->wmax = p->sensing_max_speed_radps;
    q->lsb = TWO_PI / ldexp(1.0, (int)p->sensing_angle_bits);
    q->ejump = q->wmax * q->ts + 4.0 * q->lsb;
    q->still = p->observer_standstill_speed_radps;
}

static double pll_wrap(double e) { return e - TWO_PI * floor(e / TWO_PI + 0.5); }

static double pll_limit(pll_t *q, double x)
{
    if (fabs(x) > q->wmax) {
        q->flags |= OBS_ST_SPEED_LIMIT;
        return copysign(q->wmax, x);
    }
    return x;
}

/* Returns the gated output speed; q->flags gets ANGLE_JUMP / SPEED_LIMIT. */
static double pll_step(pll_t *q, double theta_m)
{
    double e;
    q->flags = 0;
    e = pll_wrap(theta_m - q->th);
    if (q->start == 2) {            /* first sample: theta_hat = theta_m */
        q->th = theta_m;
        e = 0.0;
        q->start = 1;
        if (!q->seeding) {
            q->xi = 0.0;
            q->start = 0;
        }
    } else if (q->start == 1) {     /* second: xi = the step, theta_hat = theta_m2 */
        q->xi = pll_limit(q, fabs(e) < 1.5 * q->lsb ? 0.0 : e / q->ts);
        q->th = theta_m;
        e = 0.0;
        q->start = 0;
    } else if (fabs(e) > q->ejump) {
        q->flags |= OBS_ST_ANGLE_JUMP;
        e = 0.0;
        if (++q->jumps >= 8u) {     /* re-lock: a start from this sample, xi kept */
            q->jumps = 0;
            q->th = theta_m;
            q->start = q->seeding ? 1 : 0;
            if (q->seeding) {
                q->w = q->xi;
                return fabs(q->w) < q->still ? 0.0 : q->w;
            }
        }
    } else {
        q->jumps = 0;
    }
    if (q->start == 1) {            /* the first sample of a start predicts nothing */
        q->w = q->xi;
    } else {
        q->xi = pll_limit(q, q->xi + q->ki * q->ts * e);
        q->w = pll_limit(q, q->xi + q->kp * e);
        q->th += q->w * q->ts;
    }
    return fabs(q->w) < q->still ? 0.0 : q->w;
}

/* The sensor count as the observer reads it: the centre of its cell. */
static double theta_of_count(const rig_t *r)
{
    return TWO_PI * (angle_count(r) + 0.5) / ldexp(1.0, (int)r->p.sensing_angle_bits);
}

/* A speed profile through acceleration, reversal and rest: the fixed-point PLL follows the
 * double one to 1e-3 rad/s (the gains are rounded to < 5e-7 relative, the states to 2^-32 of a
 * turn, so the two stay within micro-rad/s; 1e-3 leaves room and is still 1e-6 of FS). A
 * sample where the double speed is within 1e-3 rad/s of the standstill gate is skipped (the
 * two may fall on either side). */
TEST(observer_pll_matches_double_pll)
{
    rig_t r;
    pll_t q;
    unsigned k, n;
    double worst = 0.0;
    rig_init(&r);
    pll_init(&q, &r.p);
    n = (unsigned)(6.0 * r.p.sensing_pwm_hz);
    for (k = 0; k < n; k++) {
        double t = k / r.p.sensing_pwm_hz, w, wd;
        w = t < 1.0 ? 300.0 * t : (t < 3.0 ? 300.0 - 400.0 * (t - 1.0) : (t < 4.0 ? -500.0 : -500.0 + 500.0 * (t - 4.0)));
        if (t > 5.0) {
            w = 0.0;
        }
        rig_step_dq(&r, 0.0, 100.0, w);
        wd = pll_step(&q, theta_of_count(&r));
        if (fabs(fabs(q.w) - q.still) > 1e-3) {
            worst = fmax(worst, fabs(r.e.wm - wd));
        }
        CHECK_EQ_INT(r.o.status & (OBS_ST_ANGLE_JUMP | OBS_ST_SPEED_LIMIT), q.flags);
    }
    CHECK(worst <= 1e-3);
    printf("note: PLL vs double PLL max |dwm| %.3g rad/s\n", worst);
}

/* Started (and re-started by observer_reset) with the rotor already turning: the two-sample
 * start seeds the speed with the step between them, whole counts per sample (docs/observer.md:
 * within 1 count = 30.7 rad/s at 12 bits, 20 kHz), and the loop pulls the rest in without a
 * jump. Measured (tests print it): within 1 % of the speed at the second sample from 400 and
 * 800 rad/s, after ~16 ms from 100 rad/s (seed 3 counts = 92 rad/s, 8 % low); the start of
 * before took 43, 311 and 1158 ms with hundreds to thousands of jump samples. Bounds: 2
 * samples at 400 and 800 rad/s, 25 ms at 100 rad/s (the loop's 2 % settling of a speed step
 * is 17 ms, docs/observer.md), both ways round, and no jump at all. The double PLL of this file
 * follows on every sample. */
TEST(observer_pll_locks_at_speed)
{
    static const double speeds[] = { 100.0, 400.0, 800.0, -100.0, -400.0, -800.0 };
    size_t i;
    for (i = 0; i < sizeof speeds / sizeof speeds[0]; i++) {
        rig_t r;
        pll_t q;
        unsigned k, n, jumps = 0, last_out = 0;
        double w = speeds[i], worst = 0.0, bound_s = fabs(w) < 200.0 ? 0.025 : 2.0 / 20000.0;
        rig_init(&r);
        pll_init(&q, &r.p);
        r.theta_cnt = 1234.567;
        n = (unsigned)(0.2 * r.p.sensing_pwm_hz);
        for (k = 0; k < n; k++) {
            double wd;
            rig_step_dq(&r, 0.0, 0.0, w);
            wd = pll_step(&q, theta_of_count(&r));
            worst = fmax(worst, fabs(r.e.wm - wd));
            jumps += (r.o.status & OBS_ST_ANGLE_JUMP) != 0 ? 1u : 0u;
            if (fabs(r.e.wm - w) > 0.01 * fabs(w)) {
                last_out = k + 1u;
            }
            CHECK_EQ_INT(r.o.status & (OBS_ST_ANGLE_JUMP | OBS_ST_SPEED_LIMIT), q.flags);
        }
        CHECK_EQ_INT(jumps, 0);
        CHECK(last_out / r.p.sensing_pwm_hz <= bound_s);
        CHECK(worst <= 1e-3);
        printf("note: PLL started at %.0f rad/s: within 1 %% from %.2f ms on (bound %.2f ms)\n", w,
               last_out * 1e3 / r.p.sensing_pwm_hz, bound_s * 1e3);
        /* observer_reset at speed: the same start again */
        observer_reset(&r.s);
        pll_init(&q, &r.p);
        last_out = 0;
        for (k = 0; k < n; k++) {
            rig_step_dq(&r, 0.0, 0.0, w);
            if (fabs(r.e.wm - w) > 0.01 * fabs(w)) {
                last_out = k + 1u;
            }
            CHECK((r.o.status & OBS_ST_ANGLE_JUMP) == 0);
        }
        CHECK(last_out / r.p.sensing_pwm_hz <= bound_s);
    }
}

/* A start at rest is what it was before the two-sample seeding: the second sample's step is 0,
 * so xi = 0 and theta_hat = theta_m, exactly as an ordinary update with e = 0. Every speed of a
 * drive from rest equals, in double, that of the start of before, and the fixed-point observer
 * follows it (to the 1e-3 rad/s of observer_pll_matches_double_pll). */
TEST(observer_start_at_rest_unchanged)
{
    rig_t r;
    pll_t now, before;
    unsigned k, n, differ = 0;
    double worst = 0.0;
    rig_init(&r);
    pll_init(&now, &r.p);
    pll_init(&before, &r.p);
    before.seeding = 0;
    r.theta_cnt = 777.3;
    n = (unsigned)(2.0 * r.p.sensing_pwm_hz);
    for (k = 0; k < n; k++) {
        double t = k / r.p.sensing_pwm_hz, w = t < 0.5 ? 0.0 : 400.0 * (t - 0.5), a, b;
        rig_step_dq(&r, 0.0, 200.0, w);
        a = pll_step(&now, theta_of_count(&r));
        b = pll_step(&before, theta_of_count(&r));
        differ += (a != b || now.th != before.th || now.xi != before.xi) ? 1u : 0u;
        worst = fmax(worst, fabs(r.e.wm - a));
    }
    CHECK_EQ_INT(differ, 0);
    CHECK(worst <= 1e-3);
}

/* Near +-max speed the angle wraps 150 times a second: no glitch, no flag, the speed within
 * 0.2 rad/s of the truth (a 16-bit sensor: the angle LSB of 9.6e-5 rad moves the speed by
 * Kp LSB = 0.06 rad/s; 0.2 allows the sum over a few samples). */
TEST(observer_pll_wraps_without_glitch)
{
    rig_t r;
    int sign;
    params_defaults(&r.p);
    r.p.sensing_angle_bits = 16.0;
    rig_calib(&r);
    for (sign = -1; sign <= 1; sign += 2) {
        unsigned k;
        double w_true = sign * 0.97 * r.p.sensing_max_speed_radps, worst = 0.0;
        observer_reset(&r.s);
        for (k = 0; k < 40000u; k++) {
            rig_step_dq(&r, 0.0, 0.0, w_true * fmin(1.0, k / 10000.0));
            if (k > 12000u) {
                worst = fmax(worst, fabs(r.e.wm - w_true));
                CHECK_EQ_INT(r.o.status & (OBS_ST_ANGLE_JUMP | OBS_ST_SPEED_LIMIT), 0);
            }
        }
        CHECK(worst <= 0.2);
    }
}

/* No drift: 100 s at a constant speed that is not a round number of counts per sample; the
 * angle estimate stays within 2 sensor counts of the sensor and the mean speed of the last
 * second is the true speed to 1e-3 rad/s. */
TEST(observer_pll_no_drift)
{
    rig_t r;
    unsigned k, n;
    double w_true = 123.456, sum = 0.0, turn, worst_e = 0.0;
    rig_init(&r);
    turn = ldexp(1.0, (int)r.p.sensing_angle_bits);
    n = (unsigned)(100.0 * r.p.sensing_pwm_hz);
    for (k = 0; k < n; k++) {
        uint32_t predicted = r.s.theta_hat;   /* the PLL's prediction for this sample */
        rig_step_dq(&r, 0.0, 0.0, w_true * fmin(1.0, k / 20000.0));
        if (k > 40000u) {
            double e = fabs((double)fx_wrap_diff((uint32_t)angle_count(&r) * r.c.angle_k + r.c.angle_half, predicted)) /
                       4294967296.0 * turn;
            worst_e = fmax(worst_e, e);
        }
        if (k >= n - (unsigned)r.p.sensing_pwm_hz) {
            sum += r.e.wm;
        }
    }
    CHECK(worst_e <= 2.0);
    CHECK_NEAR(sum / r.p.sensing_pwm_hz, w_true, 1e-3);
}

/* Angle-LSB jitter at standstill: the sensor toggles at random between two adjacent counts for
 * 5 s with no current: wm reads exactly 0 (the PLL's own speed stays near Kp * 1 LSB = 0.96
 * rad/s, inside the 2 rad/s gate), and the car does not move. */
TEST(observer_standstill_jitter_gives_no_motion)
{
    rig_t r;
    unsigned k, x = 4242u, n;
    obs_sample_t in;
    rig_init(&r);
    n = (unsigned)(5.0 * r.p.sensing_pwm_hz);
    in.ia_cnt = in.ib_cnt = in.ic_cnt = count_of(&r, 0.0);
    in.three_phase = 0;
    for (k = 0; k < n; k++) {
        x = x * 1103515245u + 12345u;
        in.theta_cnt = (uint16_t)(1000u + ((x >> 16) & 1u));
        observer_step(&r.s, &r.c, &in, &r.o);
        if (r.o.wm_q31 != 0 || r.o.vx_q31 != 0 || (r.o.status & OBS_ST_STANDSTILL) == 0) {
            CHECK_EQ_INT(r.o.wm_q31, 0);
            CHECK_EQ_INT(r.o.vx_q31, 0);
            CHECK((r.o.status & OBS_ST_STANDSTILL) != 0);
            break;
        }
    }
    CHECK_EQ_INT(r.s.vx, 0);
}

/* A one-sample glitch is coasted through (ANGLE_JUMP on that sample only, speed unmoved); a
 * sensor re-referenced by a constant offset re-locks after 8 samples and tracks again. */
TEST(observer_angle_glitch_and_relock)
{
    rig_t r;
    unsigned k, jumps = 0;
    double w_before;
    rig_init(&r);
    for (k = 0; k < 20000u; k++) {
        rig_step_dq(&r, 0.0, 0.0, 200.0 * fmin(1.0, k / 10000.0));
    }
    w_before = r.e.wm;
    CHECK_NEAR(w_before, 200.0, 2.0);
    /* a glitch: one sample 1000 counts off */
    r.theta_cnt += 1000.0;
    rig_step_dq(&r, 0.0, 0.0, 200.0);
    r.theta_cnt -= 1000.0;
    CHECK((r.o.status & OBS_ST_ANGLE_JUMP) != 0);
    CHECK_NEAR(r.e.wm, w_before, 0.5);
    rig_step_dq(&r, 0.0, 0.0, 200.0);
    CHECK((r.o.status & OBS_ST_ANGLE_JUMP) == 0);
    /* re-referenced: +1000 counts for good */
    r.theta_cnt += 1000.0;
    for (k = 0; k < 2000u; k++) {
        rig_step_dq(&r, 0.0, 0.0, 200.0);
        jumps += (r.o.status & OBS_ST_ANGLE_JUMP) != 0 ? 1u : 0u;
    }
    CHECK_EQ_INT(jumps, 8);
    CHECK_NEAR(r.e.wm, 200.0, 2.0);
}

/* Faster than max_speed: the estimate is held at +-max (SPEED_LIMIT), never beyond. */
TEST(observer_speed_limit)
{
    rig_t r;
    unsigned k, limited = 0;
    rig_init(&r);
    for (k = 0; k < 30000u; k++) {
        rig_step_dq(&r, 0.0, 0.0, 1.3 * r.p.sensing_max_speed_radps * fmin(1.0, k / 10000.0));
        CHECK(fabs(r.e.wm) <= r.p.sensing_max_speed_radps * (1.0 + 1e-6));
        limited += (r.o.status & OBS_ST_SPEED_LIMIT) != 0 ? 1u : 0u;
    }
    CHECK(limited > 0u);
}

/* ---- the standstill rule and vx ---------------------------------------------------------- */

/* At rest with no torque the car stays; a drive below the static threshold holds it; above,
 * it starts with a_free - r0; coasting down it stops at 0 and stays (never negative with a
 * forward drive); a reverse torque drives it backwards with the rolling term reversed. The
 * step of vx is checked against eq_ax() on every sample (check_closed_forms). */
TEST(observer_standstill_rule)
{
    rig_t r;
    unsigned k;
    double iq_hold, vx_before;
    eq_t q, q0;
    rig_init(&r);
    /* (a) at rest, no current */
    for (k = 0; k < 20000u; k++) {
        rig_step_dq(&r, 0.0, 0.0, 0.0);
        CHECK(r.o.vx_q31 == 0 && (r.o.status & OBS_ST_STANDSTILL) != 0);
    }
    /* (b) a drive that gives a_free = r0 / 2: held (a_free is linear in iq with id = 0) */
    eq_closed_forms(&r.p, 0.0, 0.0, 0.0, &q0);
    eq_closed_forms(&r.p, 0.0, 1.0, 0.0, &q);
    iq_hold = 0.5 * q.r0 / (q.a_cf - q0.a_cf);
    for (k = 0; k < 20000u; k++) {
        vx_before = r.e.vx;
        rig_step_dq(&r, 0.0, iq_hold, 0.0);
        check_closed_forms(&r, vx_before);
        CHECK(r.o.vx_q31 == 0 && (r.o.status & OBS_ST_STANDSTILL) != 0);
    }
    /* (c) 3 x that: it moves, ax = a_free - r0 on the first sample */
    vx_before = r.e.vx;
    rig_step_dq(&r, 0.0, 6.0 * iq_hold, 0.0);
    check_closed_forms(&r, vx_before);
    CHECK(r.e.vx > 0.0);
    for (k = 0; k < 40000u; k++) {
        vx_before = r.e.vx;
        rig_step_dq(&r, 0.0, 300.0, 0.0);
        check_closed_forms(&r, vx_before);
    }
    CHECK(r.e.vx > 1.0);
    /* (d) coast down: no torque; it stops at exactly 0 and stays, never negative */
    for (k = 0; k < 1200000u; k++) {
        vx_before = r.e.vx;
        rig_step_dq(&r, 0.0, 0.0, 0.0);
        check_closed_forms(&r, vx_before);
        CHECK(r.o.vx_q31 >= 0);
        if (r.o.vx_q31 == 0 && vx_before == 0.0) {
            break;
        }
    }
    CHECK(r.o.vx_q31 == 0 && (r.o.status & OBS_ST_STANDSTILL) != 0);
    /* (e) reverse torque from rest: backwards, ax = a_cf + 2 r1 once moving */
    for (k = 0; k < 20000u; k++) {
        vx_before = r.e.vx;
        rig_step_dq(&r, 0.0, -200.0, 0.0);
        check_closed_forms(&r, vx_before);
    }
    CHECK(r.e.vx < -0.1);
    /* and it stops again when the torque goes: back to exactly 0, not through it */
    for (k = 0; k < 1200000u && r.o.vx_q31 != 0; k++) {
        vx_before = r.e.vx;
        rig_step_dq(&r, 0.0, 0.0, 0.0);
        check_closed_forms(&r, vx_before);
        CHECK(r.o.vx_q31 <= 0);
    }
    CHECK_EQ_INT(r.o.vx_q31, 0);
}

/* 10 million 50 us steps (500 s) of drive, cruise, braking and stops: vx agrees within
 * 0.005 m/s, at every sample, with a double integral of the standstill rule's acceleration
 * computed from the observer's own ax (= a_cf) output. The difference is the rounding of vx_k
 * (< 2^-15 relative at the default scales) and of the rule's constants. */
TEST(observer_vx_integrator_10M_steps)
{
    rig_t r;
    unsigned long k;
    double vx_d = 0.0, worst = 0.0, ts, vmax = 0.0, vx_obs = 0.0;
    obs_sample_t in;
    eq_t q;
    rig_init(&r);
    eq_closed_forms(&r.p, 0.0, 0.0, 0.0, &q);   /* for r1, r0 */
    ts = 1.0 / r.p.sensing_pwm_hz;
    in.theta_cnt = 0;
    in.three_phase = 0;
    in.ic_cnt = count_of(&r, 0.0);
    for (k = 0; k < 10000000ul; k++) {
        double t = (double)(k % 1000000ul) * ts, iq, ax, vx, before = vx_d;   /* a 50 s cycle */
        /* up to 17 m/s, cruise, brake to a stop and back to -1.2 m/s, coast to a stop */
        iq = t < 12.0 ? 300.0 : (t < 25.0 ? 40.0 : (t < 36.0 ? -300.0 : 0.0));
        /* theta_e = 0: the current vector (0, iq) is i_alpha = 0, i_beta = iq */
        in.ia_cnt = count_of(&r, 0.0);
        in.ib_cnt = count_of(&r, SQRT3 / 2.0 * iq);
        observer_step(&r.s, &r.c, &in, &r.o);
        q.a_cf = r.o.ax_q31 / Q31_FS * r.fs.ax;
        ax = eq_ax(&q, vx_obs);
        vx = r.o.vx_q31 / Q31_FS * r.fs.vx;
        vx_obs = r.s.vx == 0 ? 0.0 : (r.s.vx > 0 ? 1.0 : -1.0);
        vx_d += ax * ts;
        if ((before > 0.0 && vx_d < 0.0) || (before < 0.0 && vx_d > 0.0)) {
            vx_d = 0.0;   /* the stopping rule */
        }
        if ((r.o.status & OBS_ST_STANDSTILL) != 0) {
            worst = fmax(worst, fabs(vx_d));   /* the observer stopped: so must the double */
            vx_d = 0.0;
        }
        worst = fmax(worst, fabs(vx - vx_d));
        vmax = fmax(vmax, vx);
    }
    CHECK(worst <= 0.005);
    CHECK(vmax > 10.0);
    printf("note: vx integrator, 1e7 steps: max |vx - double| = %.3g m/s (peak vx %.1f m/s)\n", worst, vmax);
}

/* reset: the estimates restart (vx = 0, the PLL re-locks on the next angle without a jump). */
TEST(observer_reset_restarts)
{
    rig_t r;
    unsigned k;
    rig_init(&r);
    for (k = 0; k < 30000u; k++) {
        rig_step_dq(&r, 0.0, 400.0, 100.0 * fmin(1.0, k / 5000.0));
    }
    CHECK(r.e.vx > 0.1 && r.e.wm > 50.0);
    observer_reset(&r.s);
    r.theta_cnt += 1500.0;
    rig_step_dq(&r, 0.0, 0.0, 0.0);
    CHECK((r.o.status & OBS_ST_ANGLE_JUMP) == 0);
    CHECK_EQ_INT(r.o.wm_q31, 0);
    CHECK_EQ_INT(r.o.vx_q31, 0);
}

/* ---- against the double reference observer (host_sim/model/reference.c) ------------------------ */

/* Four seconds of synthetic input (speed ramps both ways, torque steps, two and three currents,
 * an angle glitch): every signal within 0.01 % of its full scale, except
 *  - wm, ww: where the reference's speed is within 0.01 rad/s of the standstill gate the two
 *    may read 0 and 2 rad/s (0.18 % of FS); those samples are skipped for wm, ww and the
 *    outputs that use W (dwm, Tw, Tas, Fx, Fz, ax: the air term there is < 1e-5 of FS);
 *  - vx: compared to 0.01 % of FS too, being the integral of an ax that agrees.
 * The reference quantises nothing, so the difference is the fixed-point error itself. */
/* The signals observer_step computes: all but the estimators' (firmware/estimator.h), which
 * the PWM task adds. */
#define X(name, col, unit) +1
enum { N_ALL_SIG = 0 SIGNALS(X), N_EST_ONLY = 0 EST_SIGNALS(X), N_OBS_ONLY = N_ALL_SIG - N_EST_ONLY };
#undef X

TEST(observer_matches_reference)
{
    rig_t r;
    ref_t ref;
    unsigned k, n, skipped = 0;
    double worst[N_ALL_SIG] = { 0 };
    int j;
    rig_init(&r);
    CHECK_EQ_INT(ref_init(&ref, &r.p), 0);
    n = (unsigned)(4.0 * r.p.sensing_pwm_hz);
    for (k = 0; k < n; k++) {
        double t = k / r.p.sensing_pwm_hz, w, id, iq, turn = ldexp(1.0, (int)r.p.sensing_angle_bits);
        double te, al, be;
        obs_sample_t in;
        est_t e_ref;
        int gate;
        w = t < 2.0 ? 250.0 * t : 500.0 - 300.0 * (t - 2.0);
        iq = t < 1.0 ? 450.0 : (t < 2.5 ? 150.0 : -350.0);
        id = -0.3 * fabs(iq);
        r.theta_cnt += w / r.p.sensing_pwm_hz / TWO_PI * turn;
        in.theta_cnt = angle_count(&r);
        if (k == n / 2u) {
            in.theta_cnt = (uint16_t)((in.theta_cnt + 1234u) % (unsigned)turn);
        }
        te = TWO_PI * fmod((in.theta_cnt + 0.5) * floor(r.p.motor_poles / 2.0), turn) / turn;
        al = id * cos(te) - iq * sin(te);
        be = id * sin(te) + iq * cos(te);
        in.ia_cnt = count_of(&r, al);
        in.ib_cnt = count_of(&r, -0.5 * al + SQRT3 / 2.0 * be);
        in.ic_cnt = count_of(&r, -0.5 * al - SQRT3 / 2.0 * be + 3.0);
        in.three_phase = (uint16_t)((k / 3000u) & 1u);
        observer_step(&r.s, &r.c, &in, &r.o);
        calibgen_to_si(&r.o, &r.fs, &r.e);
        ref_step(&ref, &in, &e_ref);
        gate = fabs(fabs(ref.w_hat_radps) - r.p.observer_standstill_speed_radps) < 0.01;
        skipped += gate ? 1u : 0u;
        j = 0;
#define X(name, col, unit)                                                                   \
        if ((!gate || j < 3) && j < N_OBS_ONLY) {                                            \
            worst[j] = fmax(worst[j], fabs(r.e.name - e_ref.name) / r.fs.name * 100.0);     \
        }                                                                                    \
        j++;
        SIGNALS(X)
#undef X
        CHECK_EQ_INT(r.o.status & ~(uint32_t)OBS_ST_INPUT_SAT, e_ref.flags & ~(uint32_t)OBS_ST_INPUT_SAT);
    }
    j = 0;
#define X(name, col, unit)                                                                   \
    if (worst[j] > 0.01) {                                                                   \
        CHECK_NEAR(worst[j], 0.0, 0.01);                                                     \
        printf("  %s: %.3g %% of FS\n", col, worst[j]);                                      \
    }                                                                                        \
    j++;
    SIGNALS(X)
#undef X
    printf("note: vs reference, worst %% of FS: id %.2g iq %.2g Tm %.2g wm %.2g ax %.2g vx %.2g "
           "(%u gate samples skipped)\n", worst[0], worst[1], worst[2], worst[3], worst[11], worst[12], skipped);
}
