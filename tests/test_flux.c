/* The flux estimator (firmware/est_flux.c) on blocks made here in double precision from the
 * motor's steady-state voltage equations, vd = Rs id - we Lq iq, vq = Rs iq + we (Ld id +
 * lambda_f), with a true flux, winding resistance and inverter the estimator does not know but
 * through the params: the dq voltage at the PWM period's middle angle, to abc by the inverse
 * Park and Clarke, plus what the dead time and the devices take (Vdc td fsw + Vdrop against each
 * phase current's sign), as compare counts of the measured DC link. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "check.h"
#include "calibgen.h"
#include "est_internal.h"
#include "params.h"

#define PI_D 3.14159265358979323846
#define SQRT3_D 1.7320508075688772

typedef struct {
    params_t p;
    obs_calib_t c;
    obs_scales_t fs;
    est_flux_t f;
    est_result_t r;
    /* the truth */
    double flux, rs, td, fsw, drop, vdc;
    double winding_c;   /* the winding's temperature given to the estimator (NAN: none) */
} rig_t;

static void rig_init(rig_t *g, void (*tweak)(params_t *))
{
    char err[256];
    memset(g, 0, sizeof *g);
    params_defaults(&g->p);
    if (tweak != NULL) {
        tweak(&g->p);
    }
    if (calibgen_build(&g->p, &g->c, &g->fs, err, sizeof err) != 0) {
        check_fail(__FILE__, __LINE__, "calibgen_build: %s", err);
    }
    est_flux_reset(&g->f, &g->c.flux);
    g->flux = g->p.motor_flux_wb;
    g->rs = g->p.motor_rs_ohm;
    g->td = g->p.inverter_dead_time_s;
    g->fsw = g->p.inverter_switching_hz;
    g->drop = g->p.inverter_device_drop_v;
    g->vdc = 600.0;
    g->winding_c = NAN;
}

static uint16_t count(double x, double max)
{
    return (uint16_t)fmin(fmax(floor(x + 0.5), 0.0), max);
}

static double sgn(double x) { return (x > 0.0) ? 1.0 : ((x < 0.0) ? -1.0 : 0.0); }

/* One block: its last sample at rotor speed wm (rad/s), mechanical angle th (rad), currents
 * id, iq (A); the estimator's step. */
static void block(rig_t *g, double wm, double th, double id, double iq)
{
    const params_t *p = &g->p;
    const double pp = p->motor_poles / 2.0, we = pp * wm, ts = 1.0 / p->sensing_pwm_hz;
    const double period = p->sensing_pwm_period_cnt, vfs = p->sensing_vdc_full_scale_v;
    const double vbits = ldexp(1.0, (int)p->sensing_vdc_adc_bits);
    const double turn = ldexp(1.0, (int)p->sensing_angle_bits);
    double cnt_th = fmod(floor(th / (2.0 * PI_D) * turn), turn);
    double the = 2.0 * PI_D * (cnt_th + 0.5) / turn * pp;   /* the angle the sensor says */
    double vd = g->rs * id - we * p->motor_lq_h * iq;
    double vq = g->rs * iq + we * (p->motor_ld_h * id + g->flux);
    double tm = the - 0.5 * we * ts, al, be, ial, ibe, v[3], i[3], vdc_m;
    est_acc_t a;
    int k;
    al = vd * cos(tm) - vq * sin(tm);
    be = vd * sin(tm) + vq * cos(tm);
    ial = id * cos(the) - iq * sin(the);
    ibe = id * sin(the) + iq * cos(the);
    v[0] = al;
    v[1] = -0.5 * al + 0.5 * SQRT3_D * be;
    v[2] = -0.5 * al - 0.5 * SQRT3_D * be;
    i[0] = ial;
    i[1] = -0.5 * ial + 0.5 * SQRT3_D * ibe;
    i[2] = -0.5 * ial - 0.5 * SQRT3_D * ibe;
    memset(&a, 0, sizeof a);
    a.vs.vdc_cnt = count(g->vdc / vfs * vbits, vbits - 1.0);
    vdc_m = a.vs.vdc_cnt * vfs / vbits;
    for (k = 0; k < 3; k++) {   /* the reference the modulator is asked for: the loss added */
        double ref = v[k] + sgn(i[k]) * (g->vdc * g->td * g->fsw + g->drop);
        uint16_t c = count((ref / vdc_m + 0.5) * period, period);
        if (k == 0) { a.vs.va_cnt = c; } else if (k == 1) { a.vs.vb_cnt = c; } else { a.vs.vc_cnt = c; }
    }
    a.vs.has_v = 1u;
    a.vs.winding_c16 = isnan(g->winding_c) ? INT16_MIN : (int16_t)lround(g->winding_c * 16.0);
    a.v_id = (q15_t)lround(id / g->fs.id * 32768.0);
    a.v_iq = (q15_t)lround(iq / g->fs.iq * 32768.0);
    a.v_wm = (int32_t)floor(wm / g->fs.wm * 2147483648.0);
    a.vs.theta_cnt = (uint16_t)cnt_th;
    g->r.status = 0u;
    est_flux_step(&g->f, &g->c, &a, &g->r);
}

/* n blocks over a spread of angles, speeds and an MTPA-like current (id < 0). */
static void drive(rig_t *g, unsigned n, double wm, double i_amp)
{
    unsigned k;
    for (k = 0; k < n; k++) {
        double th = fmod(k * 2.399963, 2.0 * PI_D);   /* golden-angle steps: every angle */
        double s = 0.2 + 0.8 * (double)((k * 7u) % 11u) / 10.0;
        double iq = i_amp * s * ((k % 5u == 4u) ? -1.0 : 1.0), id = -0.4 * fabs(iq);
        block(g, wm * (0.9 + 0.2 * (double)(k % 13u) / 12.0), th, id, iq);
    }
}

static double flux_out(const rig_t *g) { return g->r.flux_q31 / 2147483648.0 * g->fs.flux; }
static double magnet_out(const rig_t *g) { return g->r.magnet_q31 / 2147483648.0 * g->fs.magnet; }

static void hot_inverter(params_t *p)
{
    p->inverter_dead_time_s = 2e-6;
    p->inverter_switching_hz = 10000.0;
    p->inverter_device_drop_v = 1.5;
}

/* A magnet 60 K hot (flux -7.2 %), a winding 80 K hot and known, 2 us of dead time at 10 kHz
 * with 1.5 V of drop: the flux to 0.1 %, its temperature to 1 K, the torque's factor with it.
 * Without the compensation (the params say no dead time) the same drive reads the flux low. */
TEST(flux_estimate_hot_magnet)
{
    rig_t g;
    double beta = -0.0012, t_mag = 80.0, want;
    rig_init(&g, hot_inverter);
    g.p.estimator_flux_learn_delivery = 0.0;
    g.c.flux.learn = 0u;
    g.flux = g.p.motor_flux_wb * (1.0 + beta * (t_mag - 20.0));
    g.rs = g.p.motor_rs_ohm * (1.0 + 0.0039 * (100.0 - 20.0));
    g.winding_c = 100.0;
    drive(&g, 500u, 400.0, 300.0);   /* below n_est: the params' flux, no bit */
    CHECK_EQ_INT(g.r.status & OBS_ST_FLUX_EST, 0u);
    CHECK_EQ_INT(g.f.k, 0);
    CHECK_NEAR(flux_out(&g), g.p.motor_flux_wb, 1e-6 + g.fs.flux / 2147483648.0 * 4.0);
    CHECK_NEAR(magnet_out(&g), 20.0, 0.01);
    drive(&g, 30000u, 400.0, 300.0);
    CHECK_EQ_INT(g.r.status & OBS_ST_FLUX_EST, OBS_ST_FLUX_EST);
    CHECK_NEAR(flux_out(&g) / g.flux, 1.0, 1e-3);
    CHECK_NEAR(magnet_out(&g), t_mag, 1.0);
    want = (double)g.c.tm_k_iq * g.flux / g.p.motor_flux_wb;
    CHECK_NEAR(g.f.k / want, 1.0, 1.5e-3);
    {   /* the inverter's loss not compensated: the flux reads low by more than 1 % */
        rig_t u;
        rig_init(&u, NULL);
        u.c.flux.learn = 0u;
        u.flux = g.flux;
        u.rs = g.rs;
        u.winding_c = 100.0;
        u.td = 2e-6;
        u.fsw = 10000.0;
        u.drop = 1.5;
        drive(&u, 30000u, 400.0, 300.0);
        CHECK(fabs(flux_out(&u) / u.flux - 1.0) > 0.01);
    }
}

/* Rs at the winding's temperature: without the sensor a winding 100 K hot reads as flux (Rs iq
 * / we), at 150 rad/s and 400 A more than 0.5 %; with it, within 0.1 %. */
TEST(flux_rs_from_the_winding)
{
    rig_t g, h;
    rig_init(&g, NULL);
    rig_init(&h, NULL);
    g.c.flux.learn = h.c.flux.learn = 0u;
    g.rs = h.rs = g.p.motor_rs_ohm * (1.0 + 0.0039 * 100.0);
    g.winding_c = 120.0;
    drive(&g, 20000u, 200.0, 400.0);
    drive(&h, 20000u, 200.0, 400.0);
    CHECK_NEAR(flux_out(&g) / g.flux, 1.0, 1e-3);
    CHECK(fabs(flux_out(&h) / h.flux - 1.0) > 5e-3);
}

/* A magnet 3 % weak at delivery: its flux reads as 25 K of temperature unless the first
 * estimate of a cold start (magnet at the winding's 25 degC) calibrates it; learned, the
 * magnet heated to 100 degC later reads within 1.5 K. */
TEST(flux_learns_the_delivery)
{
    rig_t g, h;
    const double beta = -0.0012, del = 0.97;
    rig_init(&g, NULL);
    rig_init(&h, NULL);
    h.c.flux.learn = 0u;
    CHECK_EQ_INT(g.c.flux.learn, 1u);
    g.flux = h.flux = g.p.motor_flux_wb * del * (1.0 + beta * (25.0 - 20.0));
    g.winding_c = h.winding_c = 25.0;
    drive(&g, 3000u, 400.0, 200.0);
    drive(&h, 3000u, 400.0, 200.0);
    CHECK_NEAR(magnet_out(&g), 25.0, 1.0);
    CHECK_NEAR(magnet_out(&h), 25.0 + (1.0 - del) / -beta, 2.0);
    g.flux = h.flux = g.p.motor_flux_wb * del * (1.0 + beta * (100.0 - 20.0));
    g.winding_c = h.winding_c = 110.0;
    g.rs = h.rs = g.p.motor_rs_ohm * (1.0 + 0.0039 * (110.0 - 20.0));
    drive(&g, 40000u, 400.0, 200.0);
    drive(&h, 40000u, 400.0, 200.0);
    CHECK_NEAR(magnet_out(&g), 100.0, 1.5);
    CHECK(magnet_out(&h) > 120.0);
    CHECK_NEAR(flux_out(&g) / g.flux, 1.0, 1e-3);   /* the torque's flux is the true one */
}

/* Below the speed gate, or with no voltages, nothing updates: the params' flux holds. */
TEST(flux_gated_and_without_voltages)
{
    rig_t g;
    unsigned k;
    rig_init(&g, NULL);
    g.flux = 0.9 * g.p.motor_flux_wb;
    drive(&g, 5000u, 100.0, 300.0);   /* 90 .. 110 rad/s: below 150 */
    CHECK_EQ_INT(g.f.n, 0u);
    CHECK_EQ_INT(g.r.status & OBS_ST_FLUX_EST, 0u);
    for (k = 0; k < 5000u; k++) {
        est_acc_t a;
        memset(&a, 0, sizeof a);
        a.v_wm = 1 << 30;
        a.vs.theta_cnt = (uint16_t)k;
        est_flux_step(&g.f, &g.c, &a, &g.r);
    }
    CHECK_EQ_INT(g.f.n, 0u);
    CHECK_EQ_INT(g.f.k, 0);
    CHECK_NEAR(flux_out(&g), g.p.motor_flux_wb, 1e-6);
}

/* The first estimate's rescale (est_mass.c est_mass_rescale) on the estimator as reset: M =
 * m + dm goes with the torque's scale, k_now / k_was, and the mass covariance reopens by the
 * change's square over 5 % squared of its start, fully from 5 % on, never below what it was:
 * hand-derived, 1 % -> (0.01 / 0.05)^2 = 0.04 of mass_cov_init, 10 % -> all of it. */
TEST(flux_first_estimate_rescales_the_mass)
{
    static est_state_t s;
    rig_t g;
    const double cases[3][2] = { { 1.01, 0.04 }, { 0.90, 1.0 }, { 1.004, 0.0064 } };
    unsigned i;
    rig_init(&g, NULL);
    for (i = 0; i < 3u; i++) {
        const obs_est_calib_t *c = &g.c.est;
        const int32_t k_was = 1 << 29;
        const int32_t k_now = (int32_t)lround(cases[i][0] * (double)k_was);
        double mm_before, p_small = (double)c->p1_init / 1000.0;
        estimator_init(&s, &g.c);
        s.mass.p1 = (int32_t)p_small;
        mm_before = (double)s.mass.mm;
        est_mass_rescale(&s, c, k_was, k_now);
        CHECK_NEAR((double)s.mass.mm / mm_before, cases[i][0], 2e-6);
        CHECK_NEAR((double)s.mass.p1 / (double)c->p1_init, fmax(cases[i][1], 0.001), 1e-6);
        CHECK_EQ_INT(s.brake.hold, c->hold_blocks);
    }
}
