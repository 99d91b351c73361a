/* host_sim/model/calibgen.c: the full scales against bounds derived here from EQUATIONS.md, the
 * integrity fields, the errors for what cannot be represented, the C writer (read back field
 * by field) and the SI conversion. */
#include "check.h"
#include "calibgen.h"
#include "crc32.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Two significant digits: fs / 10^(floor(log10 fs) - 1) is a whole number. */
static int readable(double fs)
{
    double m = fs / pow(10.0, floor(log10(fs)) - 1.0);
    return fabs(m - floor(m + 0.5)) < 1e-6;
}

/* Bounds over |id|, |iq| <= I_fs, |wm| <= max_speed of each output, from EQUATIONS.md: every
 * output is k1 Psi + k2 W + k0 with the constants of (19)-(22), (24) (and (12), (18)). */
typedef struct {
    double tm, wm, ww, dwm, tw, tas, fx, fz, ax, vx;
} bounds_t;

static void eq_bounds(const params_t *p, bounds_t *b)
{
    const double m = p->vehicle_mass_kg, g = p->vehicle_gravity_m_s2, rw = p->vehicle_wheel_radius_m;
    const double gr = p->vehicle_gear_ratio, eta = p->vehicle_efficiency, P = p->motor_poles;
    const double jt = p->vehicle_inertia_total_kgm2, jw = p->vehicle_wheel_inertia_kgm2;
    const double jas = p->vehicle_axle_inertia_kgm2, phi = p->vehicle_road_angle_rad;
    const double a1 = p->vehicle_cg_to_front_axle_m, a2 = p->vehicle_cg_to_rear_axle_m;
    const double h = p->vehicle_cg_height_m, mu = p->vehicle_rolling_resistance;
    const double i = p->sensing_current_full_scale_a, w = p->sensing_max_speed_radps;
    const double kair = 0.5 * p->vehicle_drag_coefficient * p->vehicle_air_density_kg_m3 *
                        p->vehicle_frontal_area_m2;
    const double jstar = jt - jw / gr, M = m + jt * gr * m / (m * rw * rw - jw);
    /* the torque of a magnet up to 1.1 flux_wb (calibgen.c FLUX_ROOM: the flux estimate's) */
    const double psi = 1.1 * p->motor_flux_wb * i + fabs(p->motor_ld_h - p->motor_lq_h) * i * i, W = w * w;
    const double s = sin(phi) + mu, r1 = mu * m * g / M;
    /* (24) */
    const double a_k1 = 3.0 * P * gr * eta / (4.0 * rw * M), a_k2 = kair * rw * rw / (gr * gr * M);
    const double a_k0 = m * g * s / M;
    /* (20) */
    const double f_k1 = 3.0 * P * gr * eta / (4.0 * rw) * (1.0 - jt * gr / (rw * rw * M));
    const double f_k2 = jt * kair / (gr * M), f_k0 = m * g * jt * gr * s / (rw * rw * M);
    /* (19), and (12) = (19) with Jas = 0 */
    const double t_k1 = 3.0 * P * gr * eta / 4.0 * (1.0 + (jas - jstar * gr) / (rw * rw * M));
    const double t_k2 = kair * rw * (jstar * gr - jas) / (gr * gr * M);
    const double t_k0 = m * g * (jstar * gr - jas) * s / (rw * M);
    const double w_k1 = 3.0 * P * gr * eta / 4.0 * (1.0 - jstar * gr / (rw * rw * M));
    const double fx_b = fabs(f_k1) * psi + fabs(f_k2) * W + fabs(f_k0);
    b->tm = 3.0 * P / 4.0 * psi;
    b->wm = w;
    b->ww = w / gr;
    /* a_cf, and what the standstill rule integrates: a_cf + 2 r1, a_cf + r1 (-+ r0, smaller) */
    b->ax = fabs(a_k1) * psi + fabs(a_k2) * W + fmax(fabs(a_k0), fmax(fabs(-a_k0 + 2.0 * r1), fabs(-a_k0 + r1)));
    b->dwm = gr / rw * (fabs(a_k1) * psi + fabs(a_k2) * W + fabs(a_k0));   /* (18) = (G/Rw)(24) */
    b->fx = fx_b;
    b->tas = fabs(t_k1) * psi + fabs(t_k2) * W + fabs(t_k0);
    b->tw = fabs(w_k1) * psi + fabs(kair * rw * jstar / (gr * M)) * W + fabs(m * g * jstar * gr * s / (rw * M));
    /* (21), (22): a constant -+ h/(a1 + a2) times Fx of (20) */
    b->fz = h / (a1 + a2) * (fabs(f_k1) * psi + fabs(f_k2) * W) +
            fmax(fabs(a2 * m * g * cos(phi) - h * f_k0), fabs(a1 * m * g * cos(phi) + h * f_k0)) / (a1 + a2);
    b->vx = w * rw / gr;
}

/* Each full scale is readable and above its bound; rounding up to two digits adds < 10 %, and a
 * bump for the rounding of the constants one more step: so below 1.25 x the bound. FS(ww) and
 * FS(dwm) are the exceptions: FS(wm) / G and (G / Rw) FS(ax) exactly, so that the observer
 * stores wm_q31 as ww_q31 and a_cf's Q31 as dwm_q31. */
static void check_scales(const params_t *p, const char *what)
{
    obs_calib_t c;
    obs_scales_t fs;
    bounds_t b;
    char err[256];
    int before = check_failures;
    CHECK_EQ_INT(calibgen_build(p, &c, &fs, err, sizeof err), 0);
    eq_bounds(p, &b);
    if (p->estimator_enable != 0.0) {   /* the estimators' axle loads, up to their heaviest mass */
        double l = p->vehicle_cg_to_front_axle_m + p->vehicle_cg_to_rear_axle_m;
        b.fz = fmax(b.fz, (p->estimator_mass_max_ratio * p->vehicle_mass_kg * p->vehicle_gravity_m_s2 *
                           fmax(p->vehicle_cg_to_front_axle_m, p->vehicle_cg_to_rear_axle_m) +
                           p->vehicle_cg_height_m * fs.fx) / l);
    }
#define FS(name, bound)                                                                      \
    do {                                                                                     \
        CHECK(readable(fs.name));                                                            \
        CHECK(fs.name > (bound));                                                            \
        CHECK(fs.name <= 1.25 * (bound));                                                    \
    } while (0)
    FS(tm, b.tm);
    FS(wm, b.wm);
    CHECK(fs.ww == fs.wm / p->vehicle_gear_ratio);   /* not rounded: ww_q31 = wm_q31 */
    CHECK(fs.ww > b.ww);
    CHECK_NEAR(fs.dwm, fs.ax * p->vehicle_gear_ratio / p->vehicle_wheel_radius_m, 1e-12 * fs.dwm);
    CHECK(fs.dwm > (b.dwm));
    FS(tw, b.tw);
    FS(tas, b.tas);
    FS(fx, b.fx);
    FS(fzf, b.fz);
    FS(ax, b.ax);
    FS(vx, b.vx);
#undef FS
    CHECK(fs.fzr == fs.fzf);
    CHECK(fs.id == p->sensing_current_full_scale_a && fs.iq == fs.id);
    if (check_failures != before) {
        printf("  params: %s\n", what);
    }
}

TEST(calibgen_full_scales_are_readable_bounds)
{
    params_t p;
    params_defaults(&p);
    check_scales(&p, "defaults");
    p.vehicle_road_angle_rad = 0.3;
    check_scales(&p, "uphill");
    params_defaults(&p);
    p.motor_lq_h = 1e-3;
    p.vehicle_axle_inertia_kgm2 = 2.0;
    p.vehicle_wheel_inertia_kgm2 = 3.0;
    check_scales(&p, "salient, inertias");
    params_defaults(&p);
    p.sensing_current_full_scale_a = 250.0;
    p.sensing_max_speed_radps = 3000.0;
    p.motor_poles = 2.0;
    check_scales(&p, "small current, fast");
}

/* The defaults' full scales, the values docs/signals.md lists (the two-digit rounding of the
 * bounds above, worked by hand: Tm 6 (1.1 * 71 + 0.12e-3 * 1e6) = 1188.6 -> 1200); and a 6-pole
 * motor's, whose rounding alone left the flux estimate's torque 0.16 % of room (FS 860): 4.5
 * (1.1 * 71 + 120) = 891.45 -> 900, the factor's room (900 - 4.5 * 120) / (4.5 * 71) = 1.12676. */
TEST(calibgen_default_full_scales)
{
    params_t p;
    obs_calib_t c;
    obs_scales_t fs;
    char err[256];
    params_defaults(&p);
    CHECK_EQ_INT(calibgen_build(&p, &c, &fs, err, sizeof err), 0);
    CHECK_NEAR(fs.tm, 1200.0, 0.0);   /* 3*8/4 * (1.1*0.071*1000 + 0.12e-3*1000^2) = 1188.6 */
    CHECK_NEAR(fs.wm, 1100.0, 0.0);   /* 1000, strictly above */
    CHECK_NEAR(fs.vx, 50.0, 0.0);     /* 1000 * 0.43 / 8.75 = 49.1 */
    CHECK_NEAR(fs.ww, 1100.0 / 8.75, 1e-12);   /* FS(wm) / G exactly: ww_q31 = wm_q31 */
    p.motor_poles = 6.0;
    CHECK_EQ_INT(calibgen_build(&p, &c, &fs, err, sizeof err), 0);
    CHECK_NEAR(fs.tm, 900.0, 0.0);
    CHECK_NEAR((double)c.flux.flux_max / (double)c.flux.flux0, (900.0 - 540.0) / 319.5, 1e-6);
}

TEST(calibgen_integrity_fields)
{
    params_t p;
    obs_calib_t c;
    obs_scales_t fs;
    obs_state_t s;
    obs_output_t o;
    obs_sample_t in = { .ia_cnt = 2048, .ib_cnt = 2048, .ic_cnt = 2048, .theta_cnt = 0, .three_phase = 0 };
    char err[256];
    params_defaults(&p);
    CHECK_EQ_INT(calibgen_build(&p, &c, &fs, err, sizeof err), 0);
    CHECK_EQ_INT(c.version, OBS_CALIB_VERSION);
    CHECK_EQ_INT(c.size, sizeof c);
    CHECK_EQ_INT(c.crc32, crc32_ieee(&c, (uint32_t)offsetof(obs_calib_t, crc32)));
    CHECK_EQ_INT(c.pwm_hz, 20000);
    CHECK_EQ_INT(c.pole_pairs, 4);
    CHECK_EQ_INT(c.adc_shift, 4);
    CHECK_EQ_INT(c.angle_shift, 20);
    CHECK_EQ_INT(c.adc_k, 64);              /* 2^(18 - 12): a count in Q17 */
    CHECK_EQ_INT(c.adc_off, -131072);       /* count 0 is -FS: -2^17 in Q17 */
    CHECK_EQ_INT(c.angle_k, 1u << 20);      /* one sensor count in turn32 */
    CHECK_EQ_INT(c.angle_half, 1u << 19);   /* half of it: the centre of the cell */
    observer_init(&s, calib_accept(&c, NULL));
    observer_step(&s, &c, &in, &o);
    CHECK((o.status & OBS_ST_CALIB_INVALID) == 0);
}

/* A coefficient that cannot be represented is an error "section.key: why" (and returns -1). */
static void check_rejects(params_t *p, const char *key)
{
    obs_calib_t c;
    obs_scales_t fs;
    char err[256] = "";
    CHECK_EQ_INT(calibgen_build(p, &c, &fs, err, sizeof err), -1);
    CHECK(strncmp(err, key, strlen(key)) == 0 && strncmp(err + strlen(key), ": ", 2) == 0);
    if (strncmp(err, key, strlen(key)) != 0) {
        printf("  got \"%s\", want a message for %s\n", err, key);
    }
}

TEST(calibgen_rejects_unrepresentable)
{
    params_t p;
    params_defaults(&p);
    p.observer_speed_bandwidth_hz = 0.5;   /* Ki Ts^2 = 2.5e-8: 106 LSB of 2^-32 */
    check_rejects(&p, "observer.speed_bandwidth_hz");
    params_defaults(&p);
    p.observer_speed_bandwidth_hz = 1000.0;   /* Kp Ts = 2 * 6283 * 5e-5 = 0.63 */
    check_rejects(&p, "observer.speed_bandwidth_hz");
    params_defaults(&p);
    p.sensing_max_speed_radps = 40000.0;   /* 2 rad a sample: more than a quarter turn */
    check_rejects(&p, "sensing.max_speed_radps");
    params_defaults(&p);
    p.sensing_max_speed_radps = 0.1;   /* 8e-7 turn a sample: 3418 LSB, below 2^12 LSB of speed */
    check_rejects(&p, "sensing.max_speed_radps");
    params_defaults(&p);
    p.sensing_angle_bits = 8.0;        /* 4 counts = 1/64 turn: Kp Ts e_jump = 3.1e-2 * 1.6e-2 turn */
    p.sensing_max_speed_radps = 20.0;  /* is 3 times max_speed Ts = 1.6e-4 turn: no free band */
    check_rejects(&p, "sensing.max_speed_radps");
    params_defaults(&p);
    p.estimator_brake_blending = 1.0;   /* series blending, but no regeneration limit to blend at */
    check_rejects(&p, "estimator.brake_blending");
}

/* The PLL's one test for both speed limits (firmware/observer.c pll_track): with |hi32(xi)| <=
 * w_free and |e| <= e_jump, neither xi nor w = hi32(xi + pll_kp e) can leave +-w_max. Checked
 * per parameter set against the bound recomputed here in 128-bit integers, then on the
 * corners and a pseudo-random sample of (xi, e) through the same expression as the core. */
TEST(calibgen_w_free_keeps_speeds_in_range)
{
    static const struct { int key; double v; } sets[] = {
        { 0, 0.0 }, { 1, 16.0 }, { 1, 8.0 }, { 2, 1000.0 }, { 2, 100000.0 }, { 3, 100.0 }, { 4, 150.0 },
    };
    size_t i;
    for (i = 0; i < sizeof sets / sizeof sets[0]; i++) {
        params_t p;
        obs_calib_t c;
        obs_scales_t fs;
        char err[256];
        unsigned k, x = 4711u;
        __int128 kp_e;
        params_defaults(&p);
        switch (sets[i].key) {
        case 1: p.sensing_angle_bits = sets[i].v; break;
        case 2: p.sensing_pwm_hz = sets[i].v; p.observer_speed_bandwidth_hz = 20.0; break;
        case 3: p.sensing_max_speed_radps = sets[i].v; break;
        case 4: p.observer_speed_bandwidth_hz = sets[i].v; break;
        default: break;
        }
        CHECK_EQ_INT(calibgen_build(&p, &c, &fs, err, sizeof err), 0);
        kp_e = (__int128)c.pll_kp * c.e_jump;   /* the largest |pll_kp e|, e_jump < 2^31 */
        CHECK(c.w_free >= 0);
        CHECK((__int128)(c.w_free + 1) * ((__int128)1 << 32) + kp_e <= (__int128)c.w_max * ((__int128)1 << 32));
        CHECK(c.w_still <= c.w_max);
        for (k = 0; k < 200000u; k++) {
            int64_t xi;
            int32_t e, w;
            int64_t hi, mag;
            x = x * 1103515245u + 12345u;   /* the first 8: the corners */
            hi = (int64_t)c.w_free - ((k > 8u) ? (int64_t)(x % ((uint32_t)c.w_free + 1u)) : 0);
            xi = ((k & 2u) ? -hi : hi) * 4294967296LL + ((k & 1u) ? 0xFFFFFFFFLL : 0);
            x = x * 1103515245u + 12345u;
            mag = (int64_t)c.e_jump - ((k > 8u) ? (int64_t)(x % c.e_jump) : 0);
            e = (int32_t)((k & 4u) ? mag : -mag);
            w = (int32_t)(((__int128)xi + (__int128)c.pll_kp * e) >> 32);
            if (w > c.w_max || w < -c.w_max) {
                CHECK(w <= c.w_max && w >= -c.w_max);
                printf("  xi %lld e %ld: w %ld beyond w_max %ld\n", (long long)xi, (long)e, (long)w,
                       (long)c.w_max);
                break;
            }
        }
    }
}

/* calibgen_write_c: the file read back gives every field, and the full scales are listed. */
TEST(calibgen_write_c_reads_back)
{
    params_t p;
    obs_calib_t c, back;
    obs_scales_t fs;
    char err[256], line[512];
    FILE *f = tmpfile();
    int seen_fs = 0, seen_def = 0, in_est = 0, in_flux = 0;
    unsigned lin = 0;
    params_defaults(&p);
    p.vehicle_road_angle_rad = -0.2;   /* some negative constants */
    CHECK_EQ_INT(calibgen_build(&p, &c, &fs, err, sizeof err), 0);
    CHECK(f != NULL);
    if (f == NULL) {
        return;
    }
    CHECK_EQ_INT(calibgen_write_c(f, &c, &fs), 0);
    rewind(f);
    memset(&back, 0, sizeof back);
    while (fgets(line, sizeof line, f) != NULL) {
        char name[64];
        long long v;
        long long k1, k2;
        seen_fs += strstr(line, "Tm_Nm") != NULL && strstr(line, "1200") != NULL;
        seen_def += strstr(line, "const obs_calib_t obs_calib = {") != NULL;
        if (sscanf(line, " { %lld , %lld }", &k1, &k2) == 2 && lin < OBS_LIN_N) {
            back.lin[lin].k1 = (q31_t)k1;
            back.lin[lin].k2 = (q31_t)k2;
            lin++;
        } else if (sscanf(line, " .%63[a-z0-9_] = %lld", name, &v) == 2) {
#define F(field)                                                                             \
            if (strcmp(name, #field) == 0) {                                                 \
                back.field = (__typeof__(back.field))v;                                      \
            }
            F(version) F(size) F(acf_k0) F(fzf_k0) F(pwm_hz) F(adc_bits) F(angle_bits)
            F(pole_pairs) F(adc_shift) F(adc_rail) F(angle_shift) F(i0_lim_q15) F(tm_k_iq)
            F(tm_k_idiq) F(pll_kp) F(pll_ki) F(w_max) F(e_jump) F(w_free) F(w_still) F(wm_shift) F(wm_gain)
            F(fzf_k) F(fz_sum) F(ax_r1) F(ax_r0) F(vx_k) F(vx_lim) F(adc_k) F(adc_off) F(angle_k)
            F(angle_half) F(crc32)
#undef F
#define EV(field) F(field)
#define F(field)                                                                             \
            if (in_est && strcmp(name, #field) == 0) {                                       \
                back.est.field = (__typeof__(back.est.field))v;                              \
            }
#define EK(field) (void)0;
            EST_CALIB_FIELDS(EV, EV, EK)
#undef F
#define F(field)                                                                             \
            if (in_flux && strcmp(name, #field) == 0) {                                      \
                back.flux.field = (__typeof__(back.flux.field))v;                            \
            }
            FLUX_CALIB_FIELDS(EV, EV, EK)
#undef F
#undef EK
#undef EV
        }
        if (sscanf(line, " .%63[a-z0-9_] = { %lld , %lld", name, &k1, &k2) == 3) {
#define EV(field)
#define EK(field)                                                                            \
            if (strcmp(name, #field) == 0) {                                                 \
                back.est.field.k = (int32_t)k1;                                              \
                back.est.field.sh = (uint32_t)k2;                                            \
            }
            EST_CALIB_FIELDS(EV, EV, EK)
#undef EK
#define EK(field)                                                                            \
            if (in_flux && strcmp(name, #field) == 0) {                                      \
                back.flux.field.k = (int32_t)k1;                                             \
                back.flux.field.sh = (uint32_t)k2;                                           \
            }
            FLUX_CALIB_FIELDS(EV, EV, EK)
#undef EK
#undef EV
        }
        in_est |= strstr(line, ".est = {") != NULL;
        in_flux |= strstr(line, ".flux = {") != NULL;
        in_est &= !in_flux;
    }
    fclose(f);
    CHECK(seen_fs == 1 && seen_def == 1);
    CHECK_EQ_INT(lin, OBS_LIN_N);
    CHECK(memcmp(&back, &c, offsetof(obs_calib_t, crc32) + sizeof c.crc32) == 0);
}

/* calibgen_to_si: Q15 / 2^15 and Q31 / 2^31 of each full scale, status copied. */
TEST(calibgen_to_si_scales)
{
    obs_output_t o;
    obs_scales_t fs;
    est_t e;
    memset(&o, 0, sizeof o);
    memset(&fs, 0, sizeof fs);
    o.id_q15 = -16384;
    o.iq_q15 = 32767;
    o.tm_q31 = 1073741824;
    o.vx_q31 = -2147483647 - 1;
    o.fzr_q31 = 536870912;
    o.status = OBS_ST_STANDSTILL | OBS_ST_ANGLE_JUMP;
    fs.id = fs.iq = 1000.0;
    fs.tm = 1200.0;
    fs.vx = 50.0;
    fs.fzr = 11000.0;
    calibgen_to_si(&o, &fs, &e);
    CHECK_NEAR(e.id, -500.0, 0.0);
    CHECK_NEAR(e.iq, 1000.0 * 32767.0 / 32768.0, 1e-12);
    CHECK_NEAR(e.tm, 600.0, 0.0);
    CHECK_NEAR(e.vx, -50.0, 0.0);
    CHECK_NEAR(e.fzr, 2750.0, 0.0);
    CHECK_EQ_INT(e.flags, OBS_ST_STANDSTILL | OBS_ST_ANGLE_JUMP);
}
