/* The powertrain plant (plant.h; docs/paper.md is the model, equation numbers are
 * ../shared/paper/EQUATIONS.md's). Everything is double precision and SI. */
#include "plant.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "noise.h"
#include "sensing.h"

#define PI_D 3.14159265358979323846
#define SQRT3 1.73205080756887729353
#define INV_SQRT3 0.57735026918962576451

/* RK4 sub-steps are chosen so that the electrical angle advances at most this much in one;
 * the local error of the rotation is then below (0.25)^5 / 120 = 8e-6 of the current. */
#define MAX_ROT_PER_SUBSTEP_RAD 0.25

/* The slip ratio's denominator never falls below this speed: at a standstill the ratio is
 * undefined, and the tyre's force gradient C Fz / v would make the equations stiff. */
#define SLIP_V_MIN_MPS 0.5

/* The built-in hills: grade in fractions of road.grade_amplitude_pct at fractions of
 * road.grade_period_m, linear in between, repeating: a flat start, a long climb, a steep
 * descent, rolling hills. */
static const double HILL_X[] = { 0.0, 0.0625, 0.15625, 0.28125, 0.375, 0.5, 0.625, 0.75, 0.875, 1.0 };
static const double HILL_G[] = { 0.0, 0.0,    1.0,     1.0,     -0.6,  -1.0, 0.2,  0.5,  -0.3,  0.0 };

static double sgn(double x) { return (x > 0.0) - (x < 0.0); }
static double sq(double x) { return x * x; }
/* fmin/fmax are library calls at -O2 without -ffast-math; the plant's values are never NaN */
static double lo(double a, double b) { return a < b ? a : b; }
static double hi(double a, double b) { return a > b ? a : b; }
static double clamp(double x, double lim) { return x > lim ? lim : (x < -lim ? -lim : x); }

static void motor_at_temperature(plant_t *pl);

static int fail(char *err, size_t errlen, const char *key, const char *why, double v)
{
    snprintf(err, errlen, "%s: %s (%.6g)", key, why, v);
    return -1;
}

int plant_init(plant_t *pl, const params_t *p, char *err, size_t errlen)
{
    double dm, denom, fn, wc, wv, zeta;
    memset(pl, 0, sizeof *pl);
    pl->prm = *p;
    pl->ts_s = 1.0 / p->sensing_pwm_hz;
    pl->ld = p->motor_ld_h;
    pl->lq = p->motor_lq_h;
    pl->inv_ld = 1.0 / pl->ld;
    pl->inv_lq = 1.0 / pl->lq;
    pl->rs = p->motor_rs_ohm;
    pl->flux = p->motor_flux_wb;
    pl->lq_sat_a = p->plant_lq_sat_a;
    thermal_init(&pl->th, p);
    motor_at_temperature(pl);
    pl->pp = p->motor_poles / 2.0;
    pl->kt = 3.0 * p->motor_poles / 4.0;
    pl->bm = p->motor_viscous_friction_nms;
    pl->jm = p->motor_rotor_inertia_kgm2;
    pl->g = p->vehicle_gear_ratio;
    pl->eta = p->vehicle_efficiency;
    pl->rw = p->vehicle_wheel_radius_m;
    pl->m = p->vehicle_mass_kg;   /* the nominal mass until the rotating inertia is derived */
    pl->grav = p->vehicle_gravity_m_s2;
    pl->sin_phi = sin(p->vehicle_road_angle_rad);
    pl->cos_phi = cos(p->vehicle_road_angle_rad);
    pl->kair = 0.5 * p->vehicle_drag_coefficient * p->vehicle_air_density_kg_m3 * p->vehicle_frontal_area_m2;
    pl->mu = p->vehicle_rolling_resistance;
    pl->a1 = p->vehicle_cg_to_front_axle_m;
    pl->a2 = p->vehicle_cg_to_rear_axle_m;
    pl->h = p->vehicle_cg_height_m;
    pl->jas = p->vehicle_axle_inertia_kgm2;
    pl->jw = p->vehicle_wheel_inertia_kgm2;

    /* The rotating inertia is whatever makes the vehicle's effective mass the paper's
     * m + dm (docs/paper.md "Inertia"): dm = J_total G m / (m Rw^2 - Jw) is an equivalent
     * mass, so referred to the motor shaft the rotating parts weigh dm Rw^2 / G^2. */
    denom = pl->m * sq(pl->rw) - pl->jw;
    if (denom <= 0.0) {
        return fail(err, errlen, "vehicle.wheel_inertia_kgm2", "must be below m Rw^2", pl->jw);
    }
    dm = p->vehicle_inertia_total_kgm2 * pl->g * pl->m / denom;
    pl->j_rot = dm * sq(pl->rw) / sq(pl->g);
    pl->j_wheel = pl->jas + pl->jw;
    pl->j_motor = pl->j_rot - pl->j_wheel / sq(pl->g);
    if (pl->j_motor < pl->jm) {
        return fail(err, errlen, "vehicle.inertia_total_kgm2",
                    "too small to hold the rotor, axle and wheel inertias (J_total/G < Jm + (Jas+Jw)/G^2)",
                    p->vehicle_inertia_total_kgm2);
    }
    /* The true mass carries the payload; the rotating parts stay those of the nominal car. */
    pl->m = p->vehicle_mass_kg + p->load_payload_kg;
    if (!(pl->m > 0.0)) {
        return fail(err, errlen, "load.payload_kg", "leaves the car no mass (mass_kg + payload <= 0)",
                    p->load_payload_kg);
    }
    pl->m_eff = pl->m + dm;
    pl->v_per_wm = pl->rw / pl->g;
    pl->inv_g = 1.0 / pl->g;
    pl->inv_rw = 1.0 / pl->rw;
    pl->inv_eta = 1.0 / pl->eta;
    pl->inv_axles = 1.0 / (pl->a1 + pl->a2);
    /* 1 / (G eta_eff j_motor + (m Rw^2 + j_wheel) / G) for braking [0] and motoring [1] */
    pl->inv_jeq[0] = 1.0 / (pl->g / pl->eta * pl->j_motor + (pl->m * sq(pl->rw) + pl->j_wheel) / pl->g);
    pl->inv_jeq[1] = 1.0 / (pl->g * pl->eta * pl->j_motor + (pl->m * sq(pl->rw) + pl->j_wheel) / pl->g);

    pl->vmax_v = p->plant_dc_link_v / SQRT3;
    pl->imax_a = p->plant_current_max_a;
    if (pl->imax_a > p->sensing_current_full_scale_a) {
        return fail(err, errlen, "plant.current_max_a", "above sensing.current_full_scale_a", pl->imax_a);
    }
    pl->pmax_w = p->plant_power_max_w;
    pl->tmax_nm = plant_mtpa_torque(pl, pl->imax_a);

    /* Current PI: the zero cancels the winding's L/Rs pole, leaving an integrator whose
     * crossover is the designed bandwidth (1.5 periods of delay cost 27 deg at 1 kHz). */
    fn = p->plant_current_bw_hz;
    if (fn > p->sensing_pwm_hz / 10.0) {
        return fail(err, errlen, "plant.current_bw_hz", "above pwm_hz / 10 (the loop's delay)", fn);
    }
    wc = 2.0 * PI_D * fn;
    pl->kp_d = wc * pl->ld;
    pl->kp_q = wc * pl->lq;
    pl->ki_d = wc * pl->rs * pl->ts_s;
    pl->ki_q = wc * pl->rs * pl->ts_s;

    /* Speed PI on the mass the torque accelerates: a 2nd-order loop with natural frequency
     * speed_bw_hz; the feed-forward does the tracking, the PI the correction. */
    wv = 2.0 * PI_D * p->driver_speed_bw_hz;
    zeta = p->driver_speed_damping;
    /* The outer loop (driver, current references) runs every `outer_div` periods, as a drive's
     * speed loop runs slower than its current loop. */
    if (p->driver_rate_hz > p->sensing_pwm_hz) {
        return fail(err, errlen, "driver.rate_hz", "above sensing.pwm_hz", p->driver_rate_hz);
    }
    pl->outer_div = (uint32_t)floor(p->sensing_pwm_hz / p->driver_rate_hz + 0.5);
    pl->kp_v = 2.0 * zeta * wv * pl->m_eff;
    pl->ki_v = wv * wv * pl->m_eff * pl->ts_s * (double)pl->outer_div;
    pl->feedforward = p->driver_feedforward != 0.0;
    pl->three_phase = p->plant_three_phase != 0.0;

    pl->i_fs_a = p->sensing_current_full_scale_a;
    pl->adc_mid = ldexp(1.0, (int)p->sensing_adc_bits - 1);
    pl->amps_per_cnt = pl->i_fs_a / pl->adc_mid;
    pl->angle_lsb_rad = 2.0 * PI_D / ldexp(1.0, (int)p->sensing_angle_bits);
    pl->noise_a = p->plant_current_noise_a;
    pl->offset_a = p->plant_current_offset_a;
    pl->angle_delay_s = p->plant_angle_delay_s;
    /* Dead time loses (or gains) Vdc td fsw of phase voltage against the current's sign. */
    pl->dead_v = p->plant_dc_link_v * p->plant_dead_time_s * p->plant_switching_hz;

    pl->boost_eff = p->plant_boost_efficiency;
    pl->inv_boost_eff = 1.0 / pl->boost_eff;
    pl->aux_w = p->plant_aux_power_w;
    pl->cap_as = p->battery_capacity_ah * 3600.0;
    pl->ocv_nom_v = p->battery_nominal_v;
    pl->ocv_span = p->battery_ocv_span;
    pl->rbat = p->battery_resistance_ohm;
    pl->inv_2rbat = pl->rbat > 0.0 ? 0.5 / pl->rbat : 0.0;
    pl->soc_per_coulomb = 1.0 / pl->cap_as;

    pl->soc = p->battery_soc_init;
    pl->stuck = 1;
    pl->vbat_v = plant_ocv(pl, pl->soc);
    noise_seed(&pl->noise, (uint64_t)p->plant_noise_seed);

    /* A real drive (docs/paper.md "A real drive"): every part is off with the defaults. */
    pl->phi0 = p->vehicle_road_angle_rad;
    if (p->road_grade_amplitude_pct > 0.0) {
        pl->grade_x = HILL_X;
        pl->grade_pct = HILL_G;
        pl->grade_n = sizeof HILL_X / sizeof HILL_X[0];
        pl->grade_sx = p->road_grade_period_m;
        pl->grade_sg = p->road_grade_amplitude_pct;
        pl->grade_period_m = p->road_grade_period_m;
    }
    pl->regen_f_n = pl->m * p->brake_regen_decel_mps2;
    pl->regen_p_w = p->brake_regen_power_w;
    pl->blend = pl->regen_f_n > 0.0 || pl->regen_p_w > 0.0;
    pl->liftoff_f_n = pl->m * p->brake_liftoff_decel_mps2;
    pl->slip_c = p->tyre_slip_stiffness;
    pl->mu_peak = p->tyre_peak_mu;
    pl->rear_drive = p->tyre_driven_axle != 0.0;
    pl->patch_mu = p->tyre_patch_mu;
    pl->patch_x0 = p->tyre_patch_start_m;
    pl->patch_x1 = p->tyre_patch_start_m + p->tyre_patch_length_m;
    pl->tcs_slip = p->tyre_tcs_slip;
    if (pl->slip_c > 0.0 && pl->h * hi(pl->mu_peak, pl->patch_mu) >= pl->a1 + pl->a2) {
        return fail(err, errlen, "tyre.peak_mu", "h mu >= the wheelbase: the car would tip over",
                    pl->mu_peak);
    }
    if (pl->patch_mu > 0.0 && pl->slip_c == 0.0) {
        return fail(err, errlen, "tyre.patch_mu", "needs tyre.slip_stiffness > 0 (ideal grip has no mu)",
                    pl->patch_mu);
    }
    /* Without the car: the driveline's inertia at the motor, braking [0] / motoring [1]. */
    pl->inv_jw[0] = 1.0 / (pl->g / pl->eta * pl->j_motor + pl->j_wheel / pl->g);
    pl->inv_jw[1] = 1.0 / (pl->g * pl->eta * pl->j_motor + pl->j_wheel / pl->g);
    if (pl->grade_n > 0) {
        pl->sin_phi = sin(plant_grade_rad(pl, 0.0));
        pl->cos_phi = cos(plant_grade_rad(pl, 0.0));
    }
    return 0;
}

int plant_set_grade(plant_t *pl, const double *x_m, const double *grade_pct, size_t n,
                    char *err, size_t errlen)
{
    if (pl->prm.road_grade_amplitude_pct > 0.0) {
        return fail(err, errlen, "road.grade_amplitude_pct", "a grade file replaces the built-in "
                    "hills: set this to 0", pl->prm.road_grade_amplitude_pct);
    }
    pl->grade_x = x_m;
    pl->grade_pct = grade_pct;
    pl->grade_n = n;
    pl->grade_sx = 1.0;
    pl->grade_sg = 1.0;
    pl->grade_period_m = 0.0;
    pl->sin_phi = sin(plant_grade_rad(pl, pl->x_m));
    pl->cos_phi = cos(plant_grade_rad(pl, pl->x_m));
    return 0;
}

double plant_grade_rad(const plant_t *pl, double x_m)
{
    const double *x = pl->grade_x, *g = pl->grade_pct;
    double u, pct;
    size_t lo_i = 0, hi_i;
    if (pl->grade_n == 0) {
        return pl->phi0;
    }
    u = x_m / pl->grade_sx;
    if (pl->grade_period_m > 0.0) {
        u -= floor(u);
    }
    if (u <= x[0]) {
        pct = g[0];
    } else if (u >= x[pl->grade_n - 1]) {
        pct = g[pl->grade_n - 1];
    } else {
        hi_i = pl->grade_n - 1;
        while (hi_i - lo_i > 1) {   /* x[lo_i] < u < x[hi_i] */
            size_t mid = (lo_i + hi_i) / 2;
            if (x[mid] <= u) {
                lo_i = mid;
            } else {
                hi_i = mid;
            }
        }
        pct = g[lo_i] + (g[hi_i] - g[lo_i]) * (u - x[lo_i]) / (x[hi_i] - x[lo_i]);
    }
    return pl->phi0 + atan(pct * pl->grade_sg / 100.0);
}

double plant_tyre_mu(const plant_t *pl, double slip)
{
    double peak = pl->mu_peak;
    if (pl->patch_mu > 0.0 && pl->x_m >= pl->patch_x0 && pl->x_m < pl->patch_x1) {
        peak = pl->patch_mu;
    }
    return peak * tanh(pl->slip_c * slip / peak);
}

double plant_ocv(const plant_t *pl, double soc)
{
    return pl->ocv_nom_v * (1.0 + pl->ocv_span * (soc - 0.5));
}

/* Slip mode: the car's speed is a state of its own (tyre.slip_stiffness > 0). */
static int slipping(const plant_t *pl)
{
    return pl->slip_c > 0.0;
}

/* The q axis' magnetic energy per unit of 3/2: the integral of iq dpsi_q, Lq iq^2 / 2, or with
 * saturation Lq isat^2 (ln(1 + x) + 1 / (1 + x) - 1), x = |iq| / isat. */
static double q_energy(const plant_t *pl, double iq)
{
    double a = pl->lq_sat_a, x;
    if (a <= 0.0) {
        return 0.5 * pl->lq * sq(iq);
    }
    x = fabs(iq) / a;
    return pl->lq * a * a * (log1p(x) - x / (1.0 + x));
}

double plant_stored_energy(const plant_t *pl)
{
    double v = slipping(pl) ? pl->vx_mps : pl->wm_radps * pl->v_per_wm;
    if (pl->lq_sat_a > 0.0) {
        return 0.5 * pl->m * v * v + 0.5 * pl->j_rot * sq(pl->wm_radps)
             + 1.5 * (0.5 * pl->ld * sq(pl->id_a) + q_energy(pl, pl->iq_a));
    }
    return 0.5 * pl->m * v * v + 0.5 * pl->j_rot * sq(pl->wm_radps)
         + 0.75 * (pl->ld * sq(pl->id_a) + pl->lq * sq(pl->iq_a));
}

void plant_energy_reset(plant_t *pl)
{
    memset(&pl->e, 0, sizeof pl->e);
    pl->stored0_j = plant_stored_energy(pl);
}

double plant_energy_residual_j(const plant_t *pl)
{
    const plant_energy_t *e = &pl->e;
    return e->battery - (e->battery_r + e->boost + e->aux + e->copper + e->friction + e->gear
                         + e->rolling + e->air + e->grade + e->held + e->brake + e->slip
                         + plant_stored_energy(pl) - pl->stored0_j);
}

/* --- mechanics ------------------------------------------------------------------------------ */

/* Driving resistances (16), opposing the motion: s_v is the sign of the speed (fixed over an
 * integration step so that the rolling term does not chatter at a stop). */
static double resistance_n(const plant_t *pl, double v, double s_v)
{
    return pl->m * pl->grav * (pl->sin_phi + pl->mu * pl->cos_phi * s_v) + pl->kair * v * fabs(v);
}

/* The gearbox passes G eta of its input torque while the motor drives, G / eta while it brakes. */
static double eta_eff(const plant_t *pl, double t_net, double wm)
{
    return (t_net * wm >= 0.0) ? pl->eta : pl->inv_eta;
}

/* Rotor acceleration of the rigid driveline: the motor side (rotor, gearbox) and the wheel side
 * (axles, wheels, vehicle) joined by the gear:
 *   j_motor dwm = Tm - Bm wm - Tgear,   G eta Tgear = Rw Fres + (m Rw^2 + j_wheel) dwm / G. */
static double rotor_accel(const plant_t *pl, double tm, double wm, double s_v)
{
    double t_net = tm - pl->bm * wm;
    int motoring = t_net * wm >= 0.0;
    double ge = motoring ? pl->g * pl->eta : pl->g * pl->inv_eta;
    double v = wm * pl->v_per_wm, f_res = resistance_n(pl, v, s_v);
    if (pl->fb_n != 0.0) {
        f_res += pl->fb_n * s_v;   /* the friction brakes, against the motion */
    }
    return (ge * t_net - pl->rw * f_res) * pl->inv_jeq[motoring];
}

/* --- tyre slip (docs/paper.md "A real drive") ---------------------------------------------- */

static double slip_ratio(const plant_t *pl, double wm, double vx)
{
    double vw = wm * pl->v_per_wm;
    return (vw - vx) / hi(hi(fabs(vx), fabs(vw)), SLIP_V_MIN_MPS);
}

/* The driven axle's tyre force at rotor speed wm and car speed vx, mu(slip) times the axle's
 * load; the load follows the load transfer of the total force (tyre force minus the friction
 * brakes' fb_s, signed), solved in closed form: front Fz = (a2 W + h fb_s) / (L + h mu),
 * rear Fz = (a1 W - h fb_s) / (L - h mu). The friction brakes act on the car directly. */
static double tyre_force(const plant_t *pl, double wm, double vx, double fb_s)
{
    double mu = plant_tyre_mu(pl, slip_ratio(pl, wm, vx));
    double w = pl->m * pl->grav * pl->cos_phi, l = pl->a1 + pl->a2;
    double fz = pl->rear_drive ? (pl->a1 * w - pl->h * fb_s) / (l - pl->h * mu)
                               : (pl->a2 * w + pl->h * fb_s) / (l + pl->h * mu);
    return mu * hi(fz, 0.0);
}

/* The driveline alone (rotor, gearbox, axles, wheels) turned by the motor against the tyre. */
static double rotor_accel_slip(const plant_t *pl, double tm, double wm, double ft)
{
    double t_net = tm - pl->bm * wm;
    int motoring = t_net * wm >= 0.0;
    double ge = motoring ? pl->g * pl->eta : pl->g * pl->inv_eta;
    return (ge * t_net - pl->rw * ft) * pl->inv_jw[motoring];
}

/* The car body: m dvx/dt = F_tyre - resistances - brakes. At rest (s_v = 0) static rolling
 * friction, the grade and the brakes hold it until the tyre force beats them, forwards. */
static double car_accel(const plant_t *pl, double ft, double vx, double s_v)
{
    if (s_v == 0.0) {
        double f = ft - pl->m * pl->grav * (pl->sin_phi + pl->mu * pl->cos_phi) - pl->fb_n;
        return f > 0.0 ? f / pl->m : 0.0;
    }
    return (ft - resistance_n(pl, vx, s_v) - pl->fb_n * s_v) / pl->m;
}

/* The controller's model of the torque: the params' constants, (6). */
static double model_torque(const plant_t *pl, double id, double iq)
{
    return pl->kt * iq * (pl->flux + (pl->ld - pl->lq) * id);   /* (6) */
}

/* The motor's q flux linkage: Lq iq, or saturating with plant.lq_sat_a. */
static double psi_q(const plant_t *pl, double iq)
{
    return pl->lq_sat_a > 0.0 ? pl->lq * iq / (1.0 + fabs(iq) / pl->lq_sat_a) : pl->lq * iq;
}

/* The motor's torque, (3P/4)(psi_d iq - psi_q id) with its true flux (the magnet's now, its
 * saturation): (6) with constant inductances. */
static double motor_torque(const plant_t *pl, double id, double iq)
{
    if (pl->lq_sat_a > 0.0) {
        return pl->kt * ((pl->flux_m + pl->ld * id) * iq - psi_q(pl, iq) * id);
    }
    return pl->kt * iq * (pl->flux_m + (pl->ld - pl->lq) * id);   /* (6) */
}

/* The magnet's flux and the winding's resistance at the temperatures now (thermal.h). */
static void motor_at_temperature(plant_t *pl)
{
    const params_t *p = &pl->prm;
    pl->flux_m = pl->flux * (1.0 + p->plant_magnet_delivery);
    pl->rs_m = pl->rs;
    if (pl->th.on) {
        pl->flux_m *= 1.0 + p->thermal_flux_temp_coeff_per_k * (pl->th.magnet_c - p->thermal_flux_ref_temp_c);
        pl->rs_m *= 1.0 + p->thermal_rs_temp_coeff_per_k * (pl->th.winding_c - p->thermal_rs_ref_temp_c);
    }
}

void plant_mechanics(const plant_t *pl, double id_a, double iq_a, double wm_radps, int stuck, est_t *o)
{
    double tm = motor_torque(pl, id_a, iq_a);
    double vx = slipping(pl) ? pl->vx_mps : 0.0, s_v = sgn(vx), fb_s = pl->fb_n * s_v;
    double ft = slipping(pl) ? tyre_force(pl, wm_radps, vx, fb_s) : 0.0;
    double dwm = stuck ? 0.0 : slipping(pl) ? rotor_accel_slip(pl, tm, wm_radps, ft)
                                            : rotor_accel(pl, tm, wm_radps, sgn(wm_radps));
    double t_net = tm - pl->bm * wm_radps;
    double tgear = t_net - pl->j_motor * dwm;
    double tas = pl->g * eta_eff(pl, t_net, wm_radps) * tgear;
    double ww = wm_radps * pl->inv_g, dww = dwm * pl->inv_g;
    o->id = id_a;
    o->iq = iq_a;
    o->tm = tm;
    o->wm = wm_radps;
    o->ww = ww;
    o->dwm = dwm;
    o->tas = tas;                                   /* torque into the axle shafts */
    o->tw = tas - pl->jas * dww;                    /* (10) */
    o->fx = (o->tw - pl->jw * dww) * pl->inv_rw;    /* tyre/road force */
    if (slipping(pl)) {
        o->fx = ft - fb_s;                          /* = the above minus the brakes */
    } else if (pl->fb_n != 0.0 && !stuck) {
        o->fx -= pl->fb_n * sgn(wm_radps);          /* total: drive minus friction brakes */
    }
    /* Load transfer as (14)-(15): the tractive force acts at the contact, everything it
     * accelerates or overcomes is taken at CG height (the paper's two-wheel model). */
    o->fzf = (pl->a2 * pl->m * pl->grav * pl->cos_phi - pl->h * o->fx) * pl->inv_axles;
    o->fzr = (pl->a1 * pl->m * pl->grav * pl->cos_phi + pl->h * o->fx) * pl->inv_axles;
    o->ax = dww * pl->rw;
    o->vx = ww * pl->rw;
    if (slipping(pl)) {
        o->ax = stuck ? 0.0 : car_accel(pl, ft, vx, s_v);
        o->vx = vx;
    }
    o->flags = stuck ? PLANT_F_STUCK : 0u;
}

/* --- current references ----------------------------------------------------------------- */

int plant_write_flux_map(const plant_t *pl, FILE *f)
{
    const int steps = 12;
    const double di = pl->imax_a / steps, lambda = pl->flux * (1.0 + pl->prm.plant_magnet_delivery);
    int j, k, rc = fprintf(f, "id_A,iq_A,psid_Wb,psiq_Wb\n") < 0 ? -1 : 0;
    for (j = -steps; j <= 0 && rc == 0; j++) {
        for (k = -steps; k <= steps && rc == 0; k++) {
            double id = j * di, iq = k * di;
            rc = fprintf(f, "%.9g,%.9g,%.9g,%.9g\n", id, iq, lambda + pl->ld * id, psi_q(pl, iq)) < 0 ? -1 : 0;
        }
    }
    return rc;
}

double plant_max_torque_nm(const params_t *p)
{
    char err[256];
    plant_t *pl = malloc(sizeof *pl);
    double t = (double)NAN;
    if (pl != NULL && plant_init(pl, p, err, sizeof err) == 0) {
        t = pl->tmax_nm;
    }
    free(pl);
    return t;
}

double plant_mtpa_torque(const plant_t *pl, double is_a)
{
    double dl = pl->lq - pl->ld, id = 0.0, iq;
    if (dl > 0.0) {
        id = (pl->flux - sqrt(sq(pl->flux) + 8.0 * sq(dl) * sq(is_a))) / (4.0 * dl);
    }
    iq = sqrt(hi(0.0, sq(is_a) - sq(id)));
    return model_torque(pl, id, iq);
}

/* The MTPA trajectory of an IPM (Ld < Lq) as a function of iq >= 0, with c = flux / (2 dL):
 * id = c - r, r = sqrt(c^2 + iq^2), and then Tm = kt iq (flux/2 + dL r), convex in iq.
 * Returns iq for torque t >= 0 and sets *id. */
static double mtpa_for_torque(plant_t *pl, double t, double *id)
{
    double dl = pl->lq - pl->ld, c, r, iq = pl->iq_mtpa_a;
    int n;
    *id = 0.0;
    if (dl <= 0.0) {
        return t / (pl->kt * pl->flux);   /* no reluctance torque to gain: id = 0 */
    }
    if (t == 0.0) {
        return 0.0;
    }
    /* Newton from the last solution: the torque moves little per period, so one or two
     * iterations reach 1e-6 A; a jump takes a few periods more. From below, the first step
     * lands above the root (T >= kt flux iq), and from above a convex f converges monotonically. */
    c = pl->flux / (2.0 * dl);
    r = sqrt(c * c + iq * iq);
    for (n = 0; n < 3; n++) {
        double f = pl->kt * iq * (0.5 * pl->flux + dl * r) - t;
        double df = pl->kt * (0.5 * pl->flux + dl * r + dl * iq * iq / r);
        double step = f / df;
        iq -= step;
        if (iq < 0.0) {
            iq = 0.0;
        }
        r = sqrt(c * c + iq * iq);
        if (fabs(step) < 1e-6) {
            break;
        }
    }
    pl->iq_mtpa_a = iq;
    *id = c - r;
    return iq;
}

/* Torque at d current id with the most q current that the voltage ellipse (flux psi, Rs
 * neglected) and the current limit allow. */
static double fw_torque(const plant_t *pl, double id, double psi)
{
    double lam = pl->flux + pl->ld * id, iq;
    if (fabs(lam) >= psi) {
        return 0.0;
    }
    iq = lo(sqrt(psi * psi - lam * lam) / pl->lq, sqrt(hi(0.0, sq(pl->imax_a) - id * id)));
    return pl->kt * iq * (pl->flux + (pl->ld - pl->lq) * id);
}

unsigned plant_current_ref(plant_t *pl, double tm_nm, double wm_radps, double *id_a, double *iq_a)
{
    double t = fabs(tm_nm), id, iq = mtpa_for_torque(pl, t, &id);
    double we = pl->pp * fabs(wm_radps);
    double vlim = pl->prm.plant_voltage_margin * pl->vmax_v;
    unsigned flags = 0;
    double vd = pl->rs * id - we * pl->lq * iq, vq = pl->rs * iq + we * (pl->ld * id + pl->flux);
    if (vd * vd + vq * vq > vlim * vlim && we > 0.0) {
        /* Flux weakening: move id down the voltage ellipse (Rs neglected) from the MTPA point
         * until the torque is reached: 5 A steps, then bisection; if the ellipse and the
         * current limit cannot give it, the most they can. */
        double psi = vlim / we, a = id, ta = fw_torque(pl, a, psi), b = a, tb = ta;
        int n;
        flags = PLANT_F_FIELD_WEAK;
        for (;;) {
            b = hi(a - 5.0, -pl->imax_a);
            tb = fw_torque(pl, b, psi);
            if (tb >= t || tb < ta || b <= -pl->imax_a) {
                break;
            }
            a = b;
            ta = tb;
        }
        if (tb >= t) {
            for (n = 0; n < 16; n++) {   /* T(a) < t <= T(b): bisect to 5 A / 2^16 */
                double c = 0.5 * (a + b);
                if (fw_torque(pl, c, psi) >= t) {
                    b = c;
                } else {
                    a = c;
                }
            }
            id = b;
        } else {
            id = (tb < ta) ? a : b;   /* past the peak, or at the current limit */
        }
        {
            double lam_d = pl->flux + (pl->ld - pl->lq) * id;
            double iq_v = sqrt(hi(0.0, psi * psi - sq(pl->flux + pl->ld * id))) / pl->lq;
            iq = lo((lam_d > 0.0) ? t / (pl->kt * lam_d) : 0.0, iq_v);
        }
    }
    iq = lo(iq, sqrt(hi(0.0, sq(pl->imax_a) - id * id)));
    *id_a = id;
    *iq_a = (tm_nm < 0.0) ? -iq : iq;
    return flags;
}

/* --- sensing ------------------------------------------------------------------------------- */

static double sensed(plant_t *pl, double i)
{
    i += pl->offset_a;
    if (pl->noise_a > 0.0) {
        i += pl->noise_a * noise_gauss(&pl->noise);
    }
    return i;
}

/* cos and sin of (a + d) from c = cos a, s = sin a: the sensor's angle is the true one plus
 * a fraction of an LSB (or a delay), so d is small and a Taylor series replaces a sincos. */
static void rotate_small(double c, double s, double d, double *cd, double *sd)
{
    double cos_d, sin_d;
    if (d >= PI_D || d < -PI_D) {
        d -= 2.0 * PI_D * floor(d / (2.0 * PI_D) + 0.5);   /* to [-pi, pi) */
    }
    if (fabs(d) < 0.05) {
        double d2 = d * d;   /* truncation below 0.05^6/720 = 2e-11 */
        cos_d = 1.0 - d2 / 2.0 * (1.0 - d2 / 12.0);
        sin_d = d * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0));
    } else {
        cos_d = cos(d);
        sin_d = sin(d);
    }
    *cd = c * cos_d - s * sin_d;
    *sd = s * cos_d + c * sin_d;
}

static double cnt_to_a(const plant_t *pl, uint16_t cnt)
{
    return ((double)cnt - pl->adc_mid) * pl->amps_per_cnt;
}

/* --- integration of one period ------------------------------------------------------------ */

typedef struct {
    double id, iq, wm, th;
    double vx;      /* slip mode only: the car's speed */
} xstate_t;

typedef struct {
    double vd, vq, s_v;
    int frozen;     /* the rotor does not move (held at rest, or speed locked) */
} xinput_t;

static void deriv(const plant_t *pl, const xstate_t *x, const xinput_t *u, xstate_t *dx)
{
    double we = pl->pp * x->wm;
    if (pl->lq_sat_a > 0.0) {   /* dpsi_q/dt = Lq,inc diq/dt, Lq,inc = Lq / (1 + |iq| / isat)^2 */
        double r = 1.0 + fabs(x->iq) / pl->lq_sat_a;
        dx->id = (u->vd - pl->rs_m * x->id + we * psi_q(pl, x->iq)) * pl->inv_ld;
        dx->iq = (u->vq - pl->rs_m * x->iq - we * (pl->ld * x->id + pl->flux_m)) * pl->inv_lq * r * r;
    } else {
        dx->id = (u->vd - pl->rs_m * x->id + we * pl->lq * x->iq) * pl->inv_ld;               /* (3), (5) */
        dx->iq = (u->vq - pl->rs_m * x->iq - we * (pl->ld * x->id + pl->flux_m)) * pl->inv_lq; /* (4), (5) */
    }
    dx->th = x->wm;
    dx->vx = 0.0;
    if (u->frozen) {
        dx->wm = 0.0;
    } else if (slipping(pl)) {
        double ft = tyre_force(pl, x->wm, x->vx, pl->fb_n * u->s_v);
        dx->wm = rotor_accel_slip(pl, motor_torque(pl, x->id, x->iq), x->wm, ft);
        dx->vx = car_accel(pl, ft, x->vx, u->s_v);
    } else {
        dx->wm = rotor_accel(pl, motor_torque(pl, x->id, x->iq), x->wm, u->s_v);
    }
}

static void axpy(xstate_t *out, const xstate_t *x, double a, const xstate_t *d)
{
    out->id = x->id + a * d->id;
    out->iq = x->iq + a * d->iq;
    out->wm = x->wm + a * d->wm;
    out->th = x->th + a * d->th;
    out->vx = x->vx + a * d->vx;
}

static void rk4(const plant_t *pl, xstate_t *x, const xinput_t *u, double h)
{
    xstate_t k1, k2, k3, k4, t;
    deriv(pl, x, u, &k1);
    axpy(&t, x, 0.5 * h, &k1);
    deriv(pl, &t, u, &k2);
    axpy(&t, x, 0.5 * h, &k2);
    deriv(pl, &t, u, &k3);
    axpy(&t, x, h, &k3);
    deriv(pl, &t, u, &k4);
    double h6 = h * (1.0 / 6.0);
    x->id += h6 * (k1.id + 2.0 * k2.id + 2.0 * k3.id + k4.id);
    x->iq += h6 * (k1.iq + 2.0 * k2.iq + 2.0 * k3.iq + k4.iq);
    x->wm += h6 * (k1.wm + 2.0 * k2.wm + 2.0 * k3.wm + k4.wm);
    x->th += h6 * (k1.th + 2.0 * k2.th + 2.0 * k3.th + k4.th);
    x->vx += h6 * (k1.vx + 2.0 * k2.vx + 2.0 * k3.vx + k4.vx);
}

/* Gearbox loss (1 - eta_eff) Tgear wm, >= 0 whichever way the power flows. */
static double gear_loss_w(const plant_t *pl, double id, double iq, double wm, int stuck)
{
    est_t o;
    double t_net;
    if (pl->eta >= 1.0 || stuck) {
        return 0.0;
    }
    plant_mechanics(pl, id, iq, wm, stuck, &o);
    t_net = o.tm - pl->bm * wm;
    return (1.0 - eta_eff(pl, t_net, wm)) * (t_net - pl->j_motor * o.dwm) * wm;
}

/* Power balance of the boost and the cells for one period's DC-link energy. Returns
 * PLANT_F_BATT_LIM when the cells cannot deliver it. */
static unsigned battery_step(plant_t *pl, double p_dc_w)
{
    double ts = pl->ts_s, ocv = plant_ocv(pl, pl->soc);
    unsigned flags = 0;
    double p_in = (p_dc_w >= 0.0) ? p_dc_w * pl->inv_boost_eff : p_dc_w * pl->boost_eff;
    double p_t = p_in + pl->aux_w, i, disc;
    if (pl->rbat > 0.0) {
        /* p_t = (ocv - R i) i */
        disc = ocv * ocv - 4.0 * pl->rbat * p_t;
        if (disc < 0.0) {
            disc = 0.0;   /* beyond the cells' maximum power: they give what they can */
            flags = PLANT_F_BATT_LIM;
        }
        i = (ocv - sqrt(disc)) * pl->inv_2rbat;
    } else {
        i = p_t / ocv;
    }
    pl->ibat_a = i;
    pl->vbat_v = ocv - pl->rbat * i;
    pl->pbat_w = pl->vbat_v * i;
    pl->soc -= i * pl->soc_per_coulomb * ts;
    pl->e.battery += ocv * i * ts;
    pl->e.battery_r += pl->rbat * i * i * ts;
    pl->e.boost += (p_in - p_dc_w) * ts;
    pl->e.aux += pl->aux_w * ts;
    pl->e.dc_link += p_dc_w * ts;
    return flags;
}

/* Resistance powers at speed v: rolling, air, grade (W). */
static void resistance_powers(const plant_t *pl, double v, double out[3])
{
    out[0] = pl->mu * pl->m * pl->grav * pl->cos_phi * fabs(v);
    out[1] = pl->kair * fabs(v) * v * v;
    out[2] = pl->m * pl->grav * pl->sin_phi * v;
}

/* At rest: the drive force less the grade's, and the static rolling friction that holds
 * against it (EQUATIONS.md "Standstill and direction"). */
static double free_force(const plant_t *pl)
{
    return pl->g * pl->eta * motor_torque(pl, pl->id_a, pl->iq_a) * pl->inv_rw - pl->m * pl->grav * pl->sin_phi;
}

static double static_friction(const plant_t *pl)
{
    return pl->mu * pl->m * pl->grav * pl->cos_phi;
}

/* Held at rest: stopped, and the drive force does not beat grade plus static rolling friction
 * forwards. Backwards a hill-hold brake holds the car, and the driver's brake holds it when
 * told to stay. */
static int held_at_rest(const plant_t *pl)
{
    if (!pl->stuck || pl->lock_speed) {
        return 0;
    }
    if (slipping(pl)) {   /* the car at rest; a positive torque turns the wheels first */
        return pl->hold || motor_torque(pl, pl->id_a, pl->iq_a) <= 0.0;
    }
    return pl->hold || free_force(pl) <= static_friction(pl);
}

/* The friction brakes' force on a car held at rest: what the static rolling friction leaves of
 * the drive and grade forces (the brakes hold the rest; 0 on the flat without torque). */
static double holding_force(const plant_t *pl)
{
    double f = fabs(free_force(pl)) - static_friction(pl);
    return f > 0.0 ? f : 0.0;
}

/* Advance one period from the state at its start; `rest` from held_at_rest(). Returns
 * PLANT_F_BATT_LIM or 0. */
static unsigned integrate(plant_t *pl, int rest)
{
    xstate_t x = { pl->id_a, pl->iq_a, pl->wm_radps, pl->theta_m_rad, pl->vx_mps };
    xinput_t u;
    double ts = pl->ts_s, h, ratio = pl->v_per_wm;
    double id0 = pl->id_a, iq0 = pl->iq_a, w0 = pl->wm_radps, r0[3], r1[3], gl0, p_dc;
    double v0 = slipping(pl) ? pl->vx_mps : w0 * ratio, v1, p_slip0 = 0.0;
    int n, i, stuck0 = rest, slip = slipping(pl);
    unsigned flags;

    u.vd = pl->vd_v;
    u.vq = pl->vq_v;
    u.frozen = pl->lock_speed || rest;
    u.s_v = sgn(slip ? v0 : w0);
    if (slip) {
        if (u.frozen && !pl->lock_speed && x.wm != 0.0) {   /* the brake stops the wheels too */
            pl->e.held += 0.5 * pl->j_rot * x.wm * x.wm;
            x.wm = w0 = 0.0;
        }
        p_slip0 = tyre_force(pl, w0, v0, pl->fb_n * u.s_v) * (w0 * ratio - v0);
    } else if (pl->stuck && !u.frozen) {
        pl->stuck = 0;   /* breaking away, forwards */
        u.s_v = 1.0;
    }
    gl0 = gear_loss_w(pl, id0, iq0, w0, stuck0);

    n = 1 + (int)(pl->pp * fabs(w0) * ts * (1.0 / MAX_ROT_PER_SUBSTEP_RAD));
    h = (n == 1) ? ts : ts / n;
    for (i = 0; i < n; i++) {
        rk4(pl, &x, &u, h);
    }
    if (slip) {
        /* Neither the car nor the wheels reverse through zero: each is held there. */
        if (x.vx < 0.0) {
            pl->e.held += 0.5 * pl->m * x.vx * x.vx;
            x.vx = 0.0;
        }
        if (x.wm < 0.0) {
            pl->e.held += 0.5 * pl->j_rot * x.wm * x.wm;
            x.wm = 0.0;
        }
        pl->stuck = x.vx == 0.0;   /* the car at rest (its wheels may still turn) */
    } else if (!u.frozen && sgn(x.wm) != u.s_v) {
        /* The car stops within this period: it is held, it does not reverse through zero. */
        pl->e.held += 0.5 * (pl->j_rot + pl->m * ratio * ratio) * x.wm * x.wm;
        x.wm = 0.0;
        pl->stuck = 1;
    }
    if (x.th >= 2.0 * PI_D) {
        x.th -= 2.0 * PI_D;
    } else if (x.th < 0.0) {
        x.th += 2.0 * PI_D;
    }

    /* Energy accounts: trapezoids over the period (the voltages are constant in it). */
    p_dc = 1.5 * (u.vd * 0.5 * (id0 + x.id) + u.vq * 0.5 * (iq0 + x.iq));
    pl->e.copper += 1.5 * pl->rs_m * 0.5 * (sq(id0) + sq(iq0) + sq(x.id) + sq(x.iq)) * ts;
    pl->e.friction += pl->bm * 0.5 * (sq(w0) + sq(x.wm)) * ts;
    v1 = slip ? x.vx : x.wm * ratio;
    resistance_powers(pl, v0, r0);
    resistance_powers(pl, v1, r1);
    if (!stuck0) {
        pl->e.rolling += 0.5 * (r0[0] + r1[0]) * ts;
        pl->e.air += 0.5 * (r0[1] + r1[1]) * ts;
        pl->e.grade += 0.5 * (r0[2] + r1[2]) * ts;
        if (pl->fb_n != 0.0) {
            pl->e.brake += pl->fb_n * 0.5 * (fabs(v0) + fabs(v1)) * ts;
        }
    }
    if (slip) {
        double p_slip1 = tyre_force(pl, x.wm, x.vx, pl->fb_n * u.s_v) * (x.wm * ratio - x.vx);
        pl->e.slip += 0.5 * (p_slip0 + p_slip1) * ts;
    }
    pl->vx_mps = v1;
    pl->e.gear += 0.5 * (gl0 + gear_loss_w(pl, x.id, x.iq, x.wm, slip ? stuck0 : pl->stuck)) * ts;
    pl->x_m += 0.5 * (v0 + v1) * ts;

    pl->id_a = x.id;
    pl->iq_a = x.iq;
    pl->wm_radps = x.wm;
    pl->theta_m_rad = x.th;
    flags = battery_step(pl, p_dc);
    return flags;
}

int plant_outer_due(const plant_t *pl)
{
    return pl->k % pl->outer_div == 0;
}

/* --- control ------------------------------------------------------------------------------ */

/* Brake blending: of a braking force demand f < 0, the motor takes up to the regenerative
 * limits (force m * regen_decel, power regen_power / |v|), the friction brakes the rest.
 * Returns the motor's part; pl->fb_n gets the friction brakes' (>= 0). */
static double blend_brakes(plant_t *pl, double f, double v)
{
    double lim = -f;
    pl->fb_n = 0.0;
    if (!pl->blend || f >= 0.0) {
        return f;
    }
    if (pl->regen_f_n > 0.0) {
        lim = lo(lim, pl->regen_f_n);
    }
    if (pl->regen_p_w > 0.0 && fabs(v) > 0.0) {
        lim = lo(lim, pl->regen_p_w / fabs(v));
    }
    pl->fb_n = -f - lim;
    return -lim;
}

/* Traction control (slip mode), reactive as a real one is: the drive torque is capped at
 * (1 + 2 (tcs_slip - slip) / tcs_slip) times what the tyre transmits at its peak on this road
 * (its load and mu). Below tcs_slip the cap lies above the grip, so a demand beyond the grip
 * spins the wheels up; at tcs_slip it is the grip, so the spin settles there. On a dry road
 * the cap lies far above the demand. Continuous in the slip: no torque steps. */
static double tcs_torque(const plant_t *pl, double t)
{
    double ft, w, l, mu, gain;
    if (!slipping(pl) || t <= 0.0) {
        return t;
    }
    mu = plant_tyre_mu(pl, 1.0);
    w = pl->m * pl->grav * pl->cos_phi;
    l = pl->a1 + pl->a2;
    ft = mu * (pl->rear_drive ? pl->a1 * w / (l - pl->h * mu) : pl->a2 * w / (l + pl->h * mu));
    gain = hi(0.0, 1.0 + 2.0 * (pl->tcs_slip - slip_ratio(pl, pl->wm_radps, pl->vx_mps)) / pl->tcs_slip);
    return lo(t, gain * ft * pl->v_per_wm * pl->inv_eta + pl->bm * pl->wm_radps);
}

/* The driver: PI on the vehicle speed plus feed-forward of the cycle's acceleration and the
 * resistances, as a torque command inside the motor's envelope. The brake-light switch is on
 * while the demand brakes harder than the accelerator lifted does (m * liftoff_decel), and
 * while the brake holds the car at a stop. */
static double driver_torque(plant_t *pl, double v_cmd, double a_cmd, unsigned *flags)
{
    double ratio = pl->v_per_wm, v = slipping(pl) ? pl->vx_mps : pl->wm_radps * ratio;
    double e = v_cmd - v, f, t, tlim, t_lim;
    if (v_cmd <= 0.0 && a_cmd <= 0.0 && pl->stuck) {
        pl->hold = 1;      /* stopped and told to stay: the brake holds, the motor rests */
        pl->xv = 0.0;
        pl->fb_n = 0.0;
        pl->brake_sw = 1;
        return 0.0;
    }
    pl->hold = 0;
    f = pl->kp_v * e + pl->xv;
    if (pl->feedforward) {
        f += pl->m_eff * a_cmd + resistance_n(pl, v_cmd, v_cmd > 0.0 ? 1.0 : 0.0);
    }
    pl->brake_sw = f < -pl->liftoff_f_n;
    f = blend_brakes(pl, f, v);
    t = f * ratio * (f >= 0.0 ? pl->inv_eta : pl->eta) + pl->bm * pl->wm_radps;
    tlim = pl->tmax_nm;
    if (fabs(pl->wm_radps) * tlim > pl->pmax_w) {
        tlim = pl->pmax_w / fabs(pl->wm_radps);
    }
    t_lim = tcs_torque(pl, clamp(t, tlim));
    if (t_lim != t) {
        *flags |= PLANT_F_TORQUE_LIM;
    }
    if (t_lim == t || (t > t_lim) != (e > 0.0)) {
        pl->xv += pl->ki_v * e;   /* no integration further into the limit */
    }
    return t_lim;
}

/* PI current regulators with decoupling; the output is limited to the SVPWM linear range,
 * d axis first (it carries the flux weakening), and applied over the next period. */
static void current_control(plant_t *pl, double id_ref, double iq_ref, double id_m, double iq_m,
                            unsigned *flags)
{
    double we = pl->pp * pl->wm_radps, vmax = pl->vmax_v;
    double ed = id_ref - id_m, eq = iq_ref - iq_m;
    double vd = pl->kp_d * ed + pl->xd - we * pl->lq * iq_m;
    double vq = pl->kp_q * eq + pl->xq + we * (pl->ld * id_m + pl->flux);
    if (pl->lq_sat_a > 0.0) {
        /* A saturating motor's drive knows its map: the decoupling takes psi_q, the q gain the
         * incremental inductance (the loop's crossover stays the designed one). */
        double r = 1.0 + fabs(iq_m) / pl->lq_sat_a;
        vd = pl->kp_d * ed + pl->xd - we * psi_q(pl, iq_m);
        vq = pl->kp_q / (r * r) * eq + pl->xq + we * (pl->ld * id_m + pl->flux);
    }
    double vd_l = clamp(vd, vmax);
    double vq_max = sqrt(hi(0.0, vmax * vmax - vd_l * vd_l));
    double vq_l = clamp(vq, vq_max);
    if (vd_l == vd || (vd > vd_l) != (ed > 0.0)) {
        pl->xd += pl->ki_d * ed;
    }
    if (vq_l == vq || (vq > vq_l) != (eq > 0.0)) {
        pl->xq += pl->ki_q * eq;
    }
    if (vd_l != vd || vq_l != vq) {
        *flags |= PLANT_F_VOLT_LIM;
    }
    pl->vd_next_v = vd_l;
    pl->vq_next_v = vq_l;
}

/* The pole-voltage references of the period that ends at this sample (electrical angle th_e,
 * cos c, sin s), as the modulator was asked: the dq reference at the period's middle angle in
 * abc (the averaged model holds dq constant over the period: the rotating vector's mean
 * differs by 1 - sinc(we Ts / 2), 6e-4 at 30 m/s in the paper's car), the min-max zero
 * sequence of space-vector PWM added so that the poles stay within the rails up to
 * Vdc / sqrt(3), as compare counts of the measured DC link. */
static void pole_refs(const plant_t *pl, double c, double s, double th_e, obs_sample_t *smp)
{
    const params_t *p = &pl->prm;
    uint16_t *const cnt[3] = { &smp->va_cnt, &smp->vb_cnt, &smp->vc_cnt };
    double d = th_e - pl->th_ref_rad, cm, sm, al, be, v[3], v0, vdc;
    int k;
    d -= 2.0 * PI_D * floor(d / (2.0 * PI_D) + 0.5);   /* the turn since, past a wrap */
    rotate_small(c, s, -0.5 * d, &cm, &sm);
    al = pl->vd_ref_v * cm - pl->vq_ref_v * sm;
    be = pl->vd_ref_v * sm + pl->vq_ref_v * cm;
    v[0] = al;
    v[1] = -0.5 * al + 0.5 * SQRT3 * be;
    v[2] = -0.5 * al - 0.5 * SQRT3 * be;
    v0 = -0.5 * (hi(v[0], hi(v[1], v[2])) + lo(v[0], lo(v[1], v[2])));
    smp->vdc_cnt = rec_vdc_to_cnt(p, p->plant_dc_link_v);
    vdc = (double)smp->vdc_cnt * p->sensing_vdc_full_scale_v / ldexp(1.0, (int)p->sensing_vdc_adc_bits);
    for (k = 0; k < 3; k++) {
        if (rec_pole_to_cnt(p, v[k] + v0, vdc, cnt[k]) != 0) {   /* only beyond the rails */
            *cnt[k] = (v[k] + v0 > 0.0) ? (uint16_t)p->sensing_pwm_period_cnt : 0u;
        }
    }
    smp->has_v = 1u;
}

/* The winding sensor's sample (thermal.model = 1), clamped to what a recording can hold. */
static int16_t winding_sensed(plant_t *pl)
{
    int16_t c16 = INT16_MIN;
    if (pl->th.on) {
        double t = thermal_sensor_c(&pl->th);
        if (rec_winding_to_c16(t, &c16) != 0) {
            c16 = (int16_t)(t > 0.0 ? INT16_MAX : -4370);
        }
    }
    return c16;
}

/* The dead-time voltage error in dq for the phase currents' signs. */
static void dead_time_dq(const plant_t *pl, double ia, double ib, double ic, double c, double s,
                         double *dvd, double *dvq)
{
    double da = -pl->dead_v * sgn(ia), db = -pl->dead_v * sgn(ib), dc = -pl->dead_v * sgn(ic);
    double al = (2.0 * da - db - dc) / 3.0, be = (db - dc) / SQRT3;
    *dvd = al * c + be * s;
    *dvq = -al * s + be * c;
}

void plant_step(plant_t *pl, double v_cmd_mps, double a_cmd_mps2, obs_sample_t *smp, plant_truth_t *tr)
{
    const params_t *p = &pl->prm;
    double th_e = pl->pp * pl->theta_m_rad, c = cos(th_e), s = sin(th_e);
    double ia, ib, ic, ia_m, ib_m, al, be, cm, sm, th_m, id_m, iq_m, id_ref, iq_ref, tm_cmd = 0.0;
    unsigned flags = 0;
    int rest;

    if (pl->grade_n > 0) {   /* the road under the car, held over the period */
        double phi = plant_grade_rad(pl, pl->x_m);
        pl->sin_phi = sin(phi);
        pl->cos_phi = cos(phi);
    }

    /* Sampling instant: the phase currents at the PWM centre, the angle `angle_delay_s` old. */
    ia = pl->id_a * c - pl->iq_a * s;
    ib = pl->id_a * (-0.5 * c + 0.5 * SQRT3 * s) - pl->iq_a * (-0.5 * s - 0.5 * SQRT3 * c);
    ic = -ia - ib;
    smp->ia_cnt = rec_current_to_cnt(p, sensed(pl, ia));
    smp->ib_cnt = rec_current_to_cnt(p, sensed(pl, ib));
    smp->ic_cnt = pl->three_phase ? rec_current_to_cnt(p, sensed(pl, ic)) : 0;
    smp->three_phase = (uint16_t)pl->three_phase;
    smp->theta_cnt = rec_angle_to_cnt(p, pl->theta_m_rad - pl->wm_radps * pl->angle_delay_s);
    pole_refs(pl, c, s, th_e, smp);
    smp->winding_c16 = winding_sensed(pl);

    /* The controller sees what the converters delivered (half an angle LSB re-centres the
     * sensor's floor); speed for the decoupling and the driver is the true one. */
    ia_m = cnt_to_a(pl, smp->ia_cnt);
    ib_m = cnt_to_a(pl, smp->ib_cnt);
    th_m = pl->pp * ((double)smp->theta_cnt + 0.5) * pl->angle_lsb_rad;
    rotate_small(c, s, th_m - th_e, &cm, &sm);
    al = ia_m;
    be = (ia_m + 2.0 * ib_m) * INV_SQRT3;
    id_m = al * cm + be * sm;
    iq_m = -al * sm + be * cm;

    if (pl->mode == PLANT_CURRENT) {
        pl->id_ref_hold_a = pl->id_ref_a;
        pl->iq_ref_hold_a = pl->iq_ref_a;
    } else if (plant_outer_due(pl)) {
        unsigned of = 0;
        pl->tm_cmd_hold_nm = (pl->mode == PLANT_TORQUE) ? pl->tm_cmd_nm
                                                        : driver_torque(pl, v_cmd_mps, a_cmd_mps2, &of);
        of |= plant_current_ref(pl, pl->tm_cmd_hold_nm, pl->wm_radps, &pl->id_ref_hold_a, &pl->iq_ref_hold_a);
        pl->outer_flags = of;
    }
    id_ref = pl->id_ref_hold_a;
    iq_ref = pl->iq_ref_hold_a;
    tm_cmd = pl->tm_cmd_hold_nm;
    flags |= pl->outer_flags;

    rest = held_at_rest(pl);
    if (tr != NULL) {
        plant_mechanics(pl, pl->id_a, pl->iq_a, pl->wm_radps, rest || pl->lock_speed, &tr->sig);
        tr->v_cmd_mps = v_cmd_mps;
        tr->tm_cmd_nm = tm_cmd;
        tr->mass_kg = pl->m;
        tr->grade_rad = plant_grade_rad(pl, pl->x_m);
        tr->fbrake_n = rest ? holding_force(pl) : pl->fb_n;
        tr->slip = slipping(pl) ? slip_ratio(pl, pl->wm_radps, pl->vx_mps) : 0.0;
        tr->distance_m = pl->x_m;
        tr->brake = (double)pl->brake_sw;
        tr->flux_wb = pl->flux_m;
        tr->magnet_c = pl->th.magnet_c;
        tr->stator_c = pl->th.winding_c;
    }

    /* the period that starts now applies what was computed one period ago */
    pl->vd_v = pl->vd_ref_v = pl->vd_next_v;
    pl->vq_v = pl->vq_ref_v = pl->vq_next_v;
    pl->th_ref_rad = th_e;
    current_control(pl, id_ref, iq_ref, id_m, iq_m, &flags);
    if (pl->dead_v > 0.0) {
        double dvd, dvq;
        dead_time_dq(pl, ia, ib, ic, c, s, &dvd, &dvq);
        pl->vd_v += dvd;
        pl->vq_v += dvq;
    }
    flags |= integrate(pl, rest);
    pl->k++;
    if (pl->th.on) {   /* the period's losses heat the motor; the next one sees it */
        thermal_step(&pl->th, 1.5 * pl->rs_m * (sq(pl->id_a) + sq(pl->iq_a)), pl->wm_radps);
        motor_at_temperature(pl);
    }

    if (tr != NULL) {
        tr->sig.flags |= flags;
        tr->soc = pl->soc;
        tr->vbat_v = pl->vbat_v;
        tr->ibat_a = pl->ibat_a;
        tr->pbat_w = pl->pbat_w;
        tr->vd_v = pl->vd_v;
        tr->vq_v = pl->vq_v;
    }
}
