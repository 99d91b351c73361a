/* Scenario synthesis: the vehicle model inverted along a speed trace (scenario.h). */
#include "scenario.h"

#include <math.h>
#include <stdio.h>

#define TWO_PI 6.283185307179586476925
#define SQRT3_2 0.8660254037844386467637

void scen_model(const params_t *p, scen_model_t *m)
{
    double mass = p->vehicle_mass_kg, g = p->vehicle_gravity_m_s2, rw = p->vehicle_wheel_radius_m;
    double gear = p->vehicle_gear_ratio, phi = p->vehicle_road_angle_rad;
    double dm = p->vehicle_inertia_total_kgm2 * gear * mass /
                (mass * rw * rw - p->vehicle_wheel_inertia_kgm2);
    m->m_eff_kg = mass + dm;
    m->grade_n = mass * g * sin(phi);
    m->c_move_n = mass * g * (sin(phi) + p->vehicle_rolling_resistance);
    m->hold_n = p->vehicle_rolling_resistance * mass * g * cos(phi);
    m->kair_kg_m = 0.5 * p->vehicle_drag_coefficient * p->vehicle_air_density_kg_m3 *
                   p->vehicle_frontal_area_m2;
    m->tm_per_fx_m = rw / (gear * p->vehicle_efficiency);
    m->kt = 3.0 * p->motor_poles / 4.0;
    m->wm_per_v = gear / rw;
    m->pole_pairs = p->motor_poles / 2.0;
}

double scen_force_n(const scen_model_t *m, double v_mps, double a_mps2)
{
    if (v_mps > 0.0) {
        return m->m_eff_kg * a_mps2 + m->c_move_n + m->kair_kg_m * v_mps * v_mps;
    }
    if (a_mps2 > 0.0) {
        /* starting off: the observer's rule takes the static threshold off the free force */
        return m->m_eff_kg * a_mps2 + m->grade_n + m->hold_n;
    }
    /* at rest: any force within hold_n of the grade force keeps the car there. On a level road
     * or a grade friction can hold, that is no force at all; on a steeper grade, the motor holds
     * the car against the grade (the middle of the interval, so rounding cannot tip it) */
    if (fabs(m->grade_n) <= m->hold_n) {
        return 0.0;
    }
    return m->grade_n;
}

void scen_dq_for_torque(const params_t *p, int mtpa, double tm_nm, double *id_A, double *iq_A)
{
    double lf = p->motor_flux_wb, dl = p->motor_lq_h - p->motor_ld_h;
    double psi = tm_nm / (3.0 * p->motor_poles / 4.0), target = fabs(psi);
    double iq, c;
    int it;
    if (!mtpa || !(dl > 0.0) || target == 0.0) {
        *id_A = 0.0;
        *iq_A = psi / lf;
        return;
    }
    /* On the MTPA curve id = c - sqrt(c^2 + iq^2), c = lf / (2 (Lq - Ld)), the torque is
     * Psi(iq) = iq (lf/2 + dl sqrt(c^2 + iq^2)): odd, increasing and convex for iq > 0. Newton
     * from iq = |Psi| / lf (where Psi(iq) >= |Psi|, as the reluctance term only adds) therefore
     * descends monotonically onto the root. */
    c = lf / (2.0 * dl);
    iq = target / lf;
    for (it = 0; it < 60; it++) {
        double r = sqrt(c * c + iq * iq);
        double f = iq * (0.5 * lf + dl * r) - target;
        double df = 0.5 * lf + dl * r + dl * iq * iq / r;
        double step = f / df;
        iq -= step;
        if (fabs(step) <= 1e-13 * iq) {
            break;
        }
    }
    /* id = c - sqrt(c^2 + iq^2) written without the cancellation for small iq / c */
    *id_A = -iq * iq / (c + sqrt(c * c + iq * iq));
    *iq_A = psi < 0.0 ? -iq : iq;
}

void scen_phase_currents(double id_A, double iq_A, double theta_e_rad, double *ia_A, double *ib_A,
                         double *ic_A)
{
    double ce = cos(theta_e_rad), se = sin(theta_e_rad);
    double i_alpha = id_A * ce - iq_A * se;
    double i_beta = id_A * se + iq_A * ce;
    *ia_A = i_alpha;
    *ib_A = -0.5 * i_alpha + SQRT3_2 * i_beta;
    *ic_A = -0.5 * i_alpha - SQRT3_2 * i_beta;
}

int scen_init(scen_t *s, const params_t *p, const cycle_t *c, const scen_opts_t *o, char *err,
              size_t errlen)
{
    double span_s;
    if (o->mtpa && p->motor_lq_h < p->motor_ld_h) {
        snprintf(err, errlen, "motor.lq_h: MTPA here needs Lq >= Ld (Ld = %g H, Lq = %g H)",
                 p->motor_ld_h, p->motor_lq_h);
        return -1;
    }
    if (!(o->noise_a >= 0.0) || !isfinite(o->noise_a)) {
        snprintf(err, errlen, "noise_a: must be a finite number >= 0");
        return -1;
    }
    s->p = *p;
    scen_model(p, &s->m);
    s->cycle = c;
    s->o = *o;
    s->k = 0;
    span_s = cycle_end_s(c) - cycle_start_s(c);
    /* the last sample at or before the cycle's end (the small slack absorbs the rounding of
     * span * rate for whole-second cycles) */
    s->n = (uint64_t)floor(span_s * p->sensing_pwm_hz + 1e-6) + 1u;
    s->rng = o->seed;
    s->have_spare = 0;
    s->spare = 0.0;
    return 0;
}

uint64_t scen_count(const scen_t *s) { return s->n; }

/* splitmix64 (Steele, Lea & Flood 2014): a full-period 64-bit generator, good enough for
 * sensor noise and trivially seeded. */
static uint64_t splitmix64(uint64_t *state)
{
    uint64_t z = (*state += 0x9E3779B97F4A7C15u);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9u;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBu;
    return z ^ (z >> 31);
}

/* A standard normal value (Box-Muller; the second value of each pair is kept for the next call). */
static double gauss(scen_t *s)
{
    double u1, u2, r;
    if (s->have_spare) {
        s->have_spare = 0;
        return s->spare;
    }
    u1 = ((double)(splitmix64(&s->rng) >> 11) + 1.0) * 0x1p-53;   /* (0, 1]: log is finite */
    u2 = (double)(splitmix64(&s->rng) >> 11) * 0x1p-53;           /* [0, 1) */
    r = sqrt(-2.0 * log(u1));
    s->spare = r * sin(TWO_PI * u2);
    s->have_spare = 1;
    return r * cos(TWO_PI * u2);
}

static double clamp_abs(double x, double lim)
{
    return x > lim ? lim : x < -lim ? -lim : x;
}

int scen_next(scen_t *s, scen_sample_t *out)
{
    const scen_model_t *m = &s->m;
    double t, v, a, turns, frac_m, frac_e, ia, ib, ic, i_fs = s->p.sensing_current_full_scale_a;
    if (s->k >= s->n) {
        return 0;
    }
    t = cycle_start_s(s->cycle) + (double)s->k / s->p.sensing_pwm_hz;
    s->k++;
    cycle_eval(s->cycle, t, &v, &a);
    out->t_s = t;
    out->vx_mps = v;
    out->ax_mps2 = a;
    out->wm_radps = v * m->wm_per_v;
    out->tm_Nm = scen_force_n(m, v, a) * m->tm_per_fx_m;
    scen_dq_for_torque(&s->p, s->o.mtpa, out->tm_Nm, &out->id_A, &out->iq_A);
    /* angle as a turn fraction: exact distance -> turns, wrapped before scaling by P/2 */
    turns = cycle_distance_m(s->cycle, t) * m->wm_per_v / TWO_PI;
    frac_m = turns - floor(turns);
    frac_e = frac_m * m->pole_pairs;
    frac_e -= floor(frac_e);
    out->theta_m_rad = TWO_PI * frac_m;
    if (out->theta_m_rad >= TWO_PI) {
        out->theta_m_rad = 0.0;   /* frac_m just below 1 can round up to a whole turn */
    }
    scen_phase_currents(out->id_A, out->iq_A, TWO_PI * frac_e, &ia, &ib, &ic);
    fi_currents(&s->o.fault, t, TWO_PI * frac_e, &ia, &ib, &ic);
    /* SCEN_I_OVER reports the cycle's demand, not the noise's */
    out->flags = (fabs(ia) > i_fs || fabs(ib) > i_fs || fabs(ic) > i_fs) ? SCEN_I_OVER : 0u;
    if (s->o.noise_a > 0.0) {
        ia += s->o.noise_a * gauss(s);
        ib += s->o.noise_a * gauss(s);
        ic += s->o.noise_a * gauss(s);
    }
    fi_sensors(&s->o.fault, t, &s->p, &ia, &ib, &ic, &out->theta_m_rad);
    out->ia_A = clamp_abs(ia, i_fs);   /* the ADC range */
    out->ib_A = clamp_abs(ib, i_fs);
    out->ic_A = clamp_abs(ic, i_fs);
    if (fabs(out->wm_radps) > s->p.sensing_max_speed_radps) {
        out->flags |= SCEN_SPEED_OVER;
    }
    return 1;
}
