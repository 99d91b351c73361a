/* The powertrain plant (plant.h; docs/paper.md is the model, equation numbers are
 * ../shared/paper/EQUATIONS.md's). Everything is double precision and SI. */
#include "plant.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "recording.h"

#define PI_D 3.14159265358979323846
#define SQRT3 1.73205080756887729353
#define INV_SQRT3 0.57735026918962576451

/* RK4 sub-steps are chosen so that the electrical angle advances at most this much in one;
 * the local error of the rotation is then below (0.25)^5 / 120 = 8e-6 of the current. */
#define MAX_ROT_PER_SUBSTEP_RAD 0.25

static double sgn(double x) { return (x > 0.0) - (x < 0.0); }
static double sq(double x) { return x * x; }
/* fmin/fmax are library calls at -O2 without -ffast-math; the plant's values are never NaN */
static double lo(double a, double b) { return a < b ? a : b; }
static double hi(double a, double b) { return a > b ? a : b; }
static double clamp(double x, double lim) { return x > lim ? lim : (x < -lim ? -lim : x); }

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
    pl->pp = p->motor_poles / 2.0;
    pl->kt = 3.0 * p->motor_poles / 4.0;
    pl->bm = p->motor_viscous_friction_nms;
    pl->jm = p->motor_rotor_inertia_kgm2;
    pl->g = p->vehicle_gear_ratio;
    pl->eta = p->vehicle_efficiency;
    pl->rw = p->vehicle_wheel_radius_m;
    pl->m = p->vehicle_mass_kg;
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
    pl->rng = (uint64_t)p->plant_noise_seed * 0x9E3779B97F4A7C15ull + 0x2545F4914F6CDD1Dull;
    return 0;
}

double plant_ocv(const plant_t *pl, double soc)
{
    return pl->ocv_nom_v * (1.0 + pl->ocv_span * (soc - 0.5));
}

double plant_stored_energy(const plant_t *pl)
{
    double v = pl->wm_radps * pl->v_per_wm;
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
                         + e->rolling + e->air + e->grade + e->held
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
    double v = wm * pl->v_per_wm;
    return (ge * t_net - pl->rw * resistance_n(pl, v, s_v)) * pl->inv_jeq[motoring];
}

static double motor_torque(const plant_t *pl, double id, double iq)
{
    return pl->kt * iq * (pl->flux + (pl->ld - pl->lq) * id);   /* (6) */
}

void plant_mechanics(const plant_t *pl, double id_a, double iq_a, double wm_radps, int stuck, est_t *o)
{
    double tm = motor_torque(pl, id_a, iq_a);
    double dwm = stuck ? 0.0 : rotor_accel(pl, tm, wm_radps, sgn(wm_radps));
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
    /* Load transfer as (14)-(15): the tractive force acts at the contact, everything it
     * accelerates or overcomes is taken at CG height (the paper's two-wheel model). */
    o->fzf = (pl->a2 * pl->m * pl->grav * pl->cos_phi - pl->h * o->fx) * pl->inv_axles;
    o->fzr = (pl->a1 * pl->m * pl->grav * pl->cos_phi + pl->h * o->fx) * pl->inv_axles;
    o->ax = dww * pl->rw;
    o->vx = ww * pl->rw;
    o->flags = stuck ? PLANT_F_STUCK : 0u;
}

/* --- current references ----------------------------------------------------------------- */

double plant_mtpa_torque(const plant_t *pl, double is_a)
{
    double dl = pl->lq - pl->ld, id = 0.0, iq;
    if (dl > 0.0) {
        id = (pl->flux - sqrt(sq(pl->flux) + 8.0 * sq(dl) * sq(is_a))) / (4.0 * dl);
    }
    iq = sqrt(hi(0.0, sq(is_a) - sq(id)));
    return motor_torque(pl, id, iq);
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

static double uniform01(plant_t *pl)
{
    /* xorshift64*: plenty for sensor noise, and the same sequence on every machine */
    uint64_t x = pl->rng;
    x ^= x >> 12;
    x ^= x << 25;
    x ^= x >> 27;
    pl->rng = x;
    return (double)((x * 0x2545F4914F6CDD1Dull) >> 11) * (1.0 / 9007199254740992.0);
}

static double gauss(plant_t *pl)
{
    double u, v, r;
    if (pl->have_gauss) {
        pl->have_gauss = 0;
        return pl->gauss_next;
    }
    u = 1.0 - uniform01(pl);   /* (0, 1] */
    v = uniform01(pl);
    r = sqrt(-2.0 * log(u));
    pl->gauss_next = r * sin(2.0 * PI_D * v);
    pl->have_gauss = 1;
    return r * cos(2.0 * PI_D * v);
}

static double sensed(plant_t *pl, double i)
{
    i += pl->offset_a;
    if (pl->noise_a > 0.0) {
        i += pl->noise_a * gauss(pl);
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
} xstate_t;

typedef struct {
    double vd, vq, s_v;
    int frozen;     /* the rotor does not move (held at rest, or speed locked) */
} xinput_t;

static void deriv(const plant_t *pl, const xstate_t *x, const xinput_t *u, xstate_t *dx)
{
    double we = pl->pp * x->wm;
    dx->id = (u->vd - pl->rs * x->id + we * pl->lq * x->iq) * pl->inv_ld;              /* (3), (5) */
    dx->iq = (u->vq - pl->rs * x->iq - we * (pl->ld * x->id + pl->flux)) * pl->inv_lq; /* (4), (5) */
    dx->wm = u->frozen ? 0.0 : rotor_accel(pl, motor_torque(pl, x->id, x->iq), x->wm, u->s_v);
    dx->th = x->wm;
}

static void axpy(xstate_t *out, const xstate_t *x, double a, const xstate_t *d)
{
    out->id = x->id + a * d->id;
    out->iq = x->iq + a * d->iq;
    out->wm = x->wm + a * d->wm;
    out->th = x->th + a * d->th;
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

/* Held at rest: stopped, and the drive force does not beat grade plus static rolling friction
 * forwards (EQUATIONS.md "Standstill and direction"). Backwards a hill-hold brake holds the
 * car, and the driver's brake holds it when told to stay. */
static int held_at_rest(const plant_t *pl)
{
    double f_free;
    if (!pl->stuck || pl->lock_speed) {
        return 0;
    }
    f_free = pl->g * pl->eta * motor_torque(pl, pl->id_a, pl->iq_a) * pl->inv_rw - pl->m * pl->grav * pl->sin_phi;
    return pl->hold || f_free <= pl->mu * pl->m * pl->grav * pl->cos_phi;
}

/* Advance one period from the state at its start; `rest` from held_at_rest(). Returns
 * PLANT_F_BATT_LIM or 0. */
static unsigned integrate(plant_t *pl, int rest)
{
    xstate_t x = { pl->id_a, pl->iq_a, pl->wm_radps, pl->theta_m_rad };
    xinput_t u;
    double ts = pl->ts_s, h, ratio = pl->v_per_wm;
    double id0 = pl->id_a, iq0 = pl->iq_a, w0 = pl->wm_radps, r0[3], r1[3], gl0, p_dc;
    int n, i, stuck0 = rest;
    unsigned flags;

    u.vd = pl->vd_v;
    u.vq = pl->vq_v;
    u.frozen = pl->lock_speed || rest;
    u.s_v = sgn(w0);
    if (pl->stuck && !u.frozen) {
        pl->stuck = 0;   /* breaking away, forwards */
        u.s_v = 1.0;
    }
    gl0 = gear_loss_w(pl, id0, iq0, w0, stuck0);

    n = 1 + (int)(pl->pp * fabs(w0) * ts * (1.0 / MAX_ROT_PER_SUBSTEP_RAD));
    h = (n == 1) ? ts : ts / n;
    for (i = 0; i < n; i++) {
        rk4(pl, &x, &u, h);
    }
    if (!u.frozen && sgn(x.wm) != u.s_v) {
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
    pl->e.copper += 1.5 * pl->rs * 0.5 * (sq(id0) + sq(iq0) + sq(x.id) + sq(x.iq)) * ts;
    pl->e.friction += pl->bm * 0.5 * (sq(w0) + sq(x.wm)) * ts;
    resistance_powers(pl, w0 * ratio, r0);
    resistance_powers(pl, x.wm * ratio, r1);
    if (!stuck0) {
        pl->e.rolling += 0.5 * (r0[0] + r1[0]) * ts;
        pl->e.air += 0.5 * (r0[1] + r1[1]) * ts;
        pl->e.grade += 0.5 * (r0[2] + r1[2]) * ts;
    }
    pl->e.gear += 0.5 * (gl0 + gear_loss_w(pl, x.id, x.iq, x.wm, pl->stuck)) * ts;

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

/* The driver: PI on the vehicle speed plus feed-forward of the cycle's acceleration and the
 * resistances, as a torque command inside the motor's envelope. */
static double driver_torque(plant_t *pl, double v_cmd, double a_cmd, unsigned *flags)
{
    double ratio = pl->v_per_wm, v = pl->wm_radps * ratio, e = v_cmd - v, f, t, tlim, t_lim;
    if (v_cmd <= 0.0 && a_cmd <= 0.0 && pl->stuck) {
        pl->hold = 1;      /* stopped and told to stay: the brake holds, the motor rests */
        pl->xv = 0.0;
        return 0.0;
    }
    pl->hold = 0;
    f = pl->kp_v * e + pl->xv;
    if (pl->feedforward) {
        f += pl->m_eff * a_cmd + resistance_n(pl, v_cmd, v_cmd > 0.0 ? 1.0 : 0.0);
    }
    t = f * ratio * (f >= 0.0 ? pl->inv_eta : pl->eta) + pl->bm * pl->wm_radps;
    tlim = pl->tmax_nm;
    if (fabs(pl->wm_radps) * tlim > pl->pmax_w) {
        tlim = pl->pmax_w / fabs(pl->wm_radps);
    }
    t_lim = clamp(t, tlim);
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

    /* Sampling instant: the phase currents at the PWM centre, the angle `angle_delay_s` old. */
    ia = pl->id_a * c - pl->iq_a * s;
    ib = pl->id_a * (-0.5 * c + 0.5 * SQRT3 * s) - pl->iq_a * (-0.5 * s - 0.5 * SQRT3 * c);
    ic = -ia - ib;
    smp->ia_cnt = rec_current_to_cnt(p, sensed(pl, ia));
    smp->ib_cnt = rec_current_to_cnt(p, sensed(pl, ib));
    smp->ic_cnt = pl->three_phase ? rec_current_to_cnt(p, sensed(pl, ic)) : 0;
    smp->three_phase = (uint16_t)pl->three_phase;
    smp->theta_cnt = rec_angle_to_cnt(p, pl->theta_m_rad - pl->wm_radps * pl->angle_delay_s);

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
    }

    /* the period that starts now applies what was computed one period ago */
    pl->vd_v = pl->vd_next_v;
    pl->vq_v = pl->vq_next_v;
    current_control(pl, id_ref, iq_ref, id_m, iq_m, &flags);
    if (pl->dead_v > 0.0) {
        double dvd, dvq;
        dead_time_dq(pl, ia, ib, ic, c, s, &dvd, &dvq);
        pl->vd_v += dvd;
        pl->vq_v += dvq;
    }
    flags |= integrate(pl, rest);
    pl->k++;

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
