/* The estimators end to end on the plant (host_sim/sim/plant.h): the real drive of issue 9 (the
 * car 15 % heavier than the params say, hills of +-5 %, friction brakes beyond 1.5 m/s^2 of
 * regeneration with the brake-light switch, 0.5 A of current noise) on the built-in profile,
 * through the observer and the estimators exactly as the PWM task and the background task run
 * them (est_task.h: the hand-off by block parity, results two blocks late). The oracle is the
 * plant's truth. At 10 kHz (half the samples of the default, the same loops) so that the ASan
 * build stays quick; the bounds are the targets where they are met on this drive and
 * the measured value with a margin where they are not (docs/estimator.md, README "Measured"). */
#include "check.h"
#include "bg_task.h"
#include "calibgen.h"
#include "cycle.h"
#include "est_task.h"
#include "params.h"
#include "plant.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static plant_t pl;   /* large: static, off the (ASan-enlarged) stack */

/* The brake switch the estimators see (drive): the pedal's, or the plant's friction brake
 * (pedal = 0), until from_s, then stuck at `stuck` (EST_BRAKE_*); unknown throughout with
 * stuck = EST_BRAKE_UNKNOWN and from_s = 0. The run ends at end_s (0: the whole profile). */
typedef struct {
    int pedal;
    unsigned stuck;
    double from_s, end_s;
    const char *cycle;   /* a drive cycle file, or NULL: the built-in profile */
} sw_mode_t;

/* Per block of a run: mass, grade, brake force, vx, Fzf (SI), for two runs to be compared. */
#define TRACE_MAX 200000u
typedef struct {
    double m, gr, fb, vx, fzf;
} trace_t;

typedef struct {
    double vx_max, dist_t, dist_e;
    double m_max_120, m_end;
    double gr_sq, fz_sq, fz_max_120, fx_sq, ax_sq, fb_sq, fb_peak;
    double n_gr, n_mov, n_fb;   /* sample counts */
    double fx_sq_mo, fx_sq_rg, n_mo, n_rg;   /* Fx while the motor drives, regenerates */
    double t_switch, t_reset;   /* first FAULT_BRAKE_SWITCH, EST_RESET in an output (-1: none) */
    double acc_s;               /* s accelerating on the drive (truth) from from_s to t_switch */
    unsigned stops;             /* friction stops (truth) begun from from_s to t_switch */
    trace_t *trace;             /* NULL, or TRACE_MAX blocks */
    unsigned n_trace;
} drive_stats_t;

static void real_drive(params_t *p)
{
    params_defaults(p);
    p->sensing_pwm_hz = 10000.0;
    p->vehicle_efficiency = 0.95;
    p->load_payload_kg = 217.5;
    p->road_grade_amplitude_pct = 5.0;
    p->road_grade_period_m = 3200.0;
    p->brake_regen_decel_mps2 = 1.5;
    p->brake_regen_power_w = 60000.0;
    p->brake_liftoff_decel_mps2 = 0.2;
    p->plant_current_noise_a = 0.5;
    p->estimator_brake_blending = 1.0;   /* as host_sim/sim/real_drive.params */
}

static double si(q31_t x, double fs) { return x / 2147483648.0 * fs; }

/* The built-in profile on the plant with params p. The brake switch the estimator sees is the
 * pedal's (pedal = 1) or whether friction brakes act (pedal = 0: the truth of the model's
 * completeness). */
static unsigned switch_seen(const sw_mode_t *sw, const plant_truth_t *tr, double t)
{
    if (sw->stuck != EST_BRAKE_UNKNOWN && t >= sw->from_s && sw->from_s > 0.0) {
        return sw->stuck;
    }
    if (sw->stuck == EST_BRAKE_UNKNOWN && sw->from_s == 0.0) {
        return EST_BRAKE_UNKNOWN;
    }
    return (sw->pedal ? tr->brake : tr->fbrake_n) > 0.5 ? EST_BRAKE_PRESSED : EST_BRAKE_RELEASED;
}

/* What happened from sw->from_s until the switch's fault: seconds accelerating on the drive,
 * friction stops begun (the truth's). */
static void fault_exposure(const sw_mode_t *sw, const plant_truth_t *tr, double t, double dt,
                           int *was_fb, drive_stats_t *r)
{
    int fb = tr->fbrake_n > 0.25 * tr->mass_kg && tr->sig.vx > 0.5;
    if (t >= sw->from_s && r->t_switch < 0.0) {
        if (tr->sig.ax > 0.25 && tr->sig.fx > 0.0 && tr->sig.vx > 0.5) {
            r->acc_s += dt;
        }
        r->stops += (fb && !*was_fb) ? 1u : 0u;
    }
    *was_fb = fb;
}

static int drive_sw(const params_t *p, const sw_mode_t *sw, drive_stats_t *r);

static int drive(const params_t *p, int pedal, drive_stats_t *r)
{
    sw_mode_t sw = { pedal, EST_BRAKE_PRESSED, -1.0, 0.0, NULL };
    r->trace = NULL;
    return drive_sw(p, &sw, r);
}

static int drive_sw(const params_t *p, const sw_mode_t *sw, drive_stats_t *r)
{
    trace_t *trace = r->trace;
    int was_fb = 0;
    static obs_calib_t c;
    obs_scales_t fs;
    obs_state_t os;
    cycle_t cyc;
    char err[256];
    double v = 0.0, a = 0.0, t0, t_end, mg;
    uint64_t k, n;
    uint32_t block = 0u, phase = 0u, enabled;
    /* the task's slots' estimator parts (bg_task.h), aligned as the task's */
    static __attribute__((aligned(EST_TASK_SLOT_ALIGN))) est_task_slot_t slot[2];
    memset(r, 0, sizeof *r);
    r->trace = trace;
    r->t_switch = r->t_reset = -1.0;
    if (calibgen_build(p, &c, &fs, err, sizeof err) != 0 || plant_init(&pl, p, err, sizeof err) != 0) {
        check_fail(__FILE__, __LINE__, "%s", err);
        return -1;
    }
    if (sw->cycle != NULL ? cycle_load(sw->cycle, &cyc, err, sizeof err) != 0
                          : cycle_builtin(&cyc) != 0) {
        check_fail(__FILE__, __LINE__, "cycle: %s", sw->cycle != NULL ? err : "builtin");
        return -1;
    }
    observer_init(&os, calib_accept(&c, NULL));
    enabled = est_task_init(&c);
    est_task_slot_reset(&c, &slot[0]);
    est_task_slot_reset(&c, &slot[1]);
    t0 = cycle_start_s(&cyc);
    t_end = cycle_end_s(&cyc);
    if (sw->end_s > 0.0 && t0 + sw->end_s < t_end) {
        t_end = t0 + sw->end_s;
    }
    n = (uint64_t)floor((t_end - t0) * p->sensing_pwm_hz);
    mg = pl.m * p->vehicle_gravity_m_s2;
    for (k = 0; k < n; k++) {
        double t = (double)k / p->sensing_pwm_hz, e;
        obs_sample_t s;
        obs_output_t o;
        plant_truth_t tr;
        int moving;
        if (plant_outer_due(&pl)) {
            cycle_eval(&cyc, t0 + t, &v, &a);
        }
        memset(&s, 0, sizeof s);   /* no voltages unless the plant records them */
        plant_step(&pl, v, a, &s, &tr);
        observer_step(&os, &c, &s, &o);
        est_task_sample(&slot[block & 1u], enabled, &o);
        if (++phase == BG_TASK_DECIM) {   /* the block closes; its background run */
            est_task_close(&slot[block & 1u], switch_seen(sw, &tr, t), s.theta_cnt, &o);
            phase = 0u;
            est_task_run(&c, &slot[block & 1u]);
            block++;
            if (trace != NULL && r->n_trace < TRACE_MAX) {
                trace_t *row = &trace[r->n_trace++];
                row->m = si(o.mass_q31, fs.mass);
                row->gr = si(o.grade_q31, fs.grade);
                row->fb = si(o.fbrake_q31, fs.fbrake);
                row->vx = si(o.vx_q31, fs.vx);
                row->fzf = si(o.fzf_q31, fs.fzf);
            }
        }
        fault_exposure(sw, &tr, t, 1.0 / p->sensing_pwm_hz, &was_fb, r);
        if ((o.status & OBS_ST_FAULT_BRAKE_SWITCH) != 0u && r->t_switch < 0.0) {
            r->t_switch = t;
        }
        if ((o.status & OBS_ST_EST_RESET) != 0u && r->t_reset < 0.0) {
            r->t_reset = t;
        }
        moving = tr.sig.vx > 0.5;
        r->dist_t += tr.sig.vx / p->sensing_pwm_hz;
        r->dist_e += si(o.vx_q31, fs.vx) / p->sensing_pwm_hz;
        if ((o.status & OBS_ST_WHEEL_SLIP) == 0u) {
            r->vx_max = fmax(r->vx_max, fabs(si(o.vx_q31, fs.vx) - tr.sig.vx));
        }
        r->m_end = si(o.mass_q31, fs.mass);
        if (t >= 120.0) {
            r->m_max_120 = fmax(r->m_max_120, fabs(r->m_end / tr.mass_kg - 1.0));
        }
        if (moving) {
            e = (si(o.fzf_q31, fs.fzf) - tr.sig.fzf) / mg;
            r->fz_sq += e * e;
            if (t >= 120.0) {
                r->fz_max_120 = fmax(r->fz_max_120, fabs(e));
            }
            e = (si(o.fx_q31, fs.fx) - tr.sig.fx) / mg;
            r->fx_sq += e * e;
            if (tr.sig.tm * tr.sig.wm >= 0.0) {
                r->fx_sq_mo += e * e;
                r->n_mo += 1.0;
            } else {
                r->fx_sq_rg += e * e;
                r->n_rg += 1.0;
            }
            e = si(o.ax_q31, fs.ax) - tr.sig.ax;
            r->ax_sq += e * e;
            r->n_mov += 1.0;
            if (t >= 120.0) {
                e = si(o.grade_q31, fs.grade) - tr.grade_rad;
                r->gr_sq += e * e;
                r->n_gr += 1.0;
            }
        }
        if (tr.fbrake_n > 1.0 || o.fbrake_q31 != 0) {
            e = si(o.fbrake_q31, fs.fbrake) - tr.fbrake_n;
            r->fb_sq += e * e;
            r->n_fb += 1.0;
            r->fb_peak = fmax(r->fb_peak, tr.fbrake_n);
        }
    }
    r->m_end = r->m_end / pl.m - 1.0;
    cycle_free(&cyc);
    return 0;
}

TEST(estimator_real_drive)
{
    params_t p;
    drive_stats_t r;
    double deg = 3.14159265358979 / 180.0;
    real_drive(&p);
    if (drive(&p, 1, &r) != 0) {
        return;
    }
    printf("note: real drive: vx max %.3f m/s, distance %+.3f %%, mass from 120 s max %.2f %%, end "
           "%+.2f %%, grade %.2f deg RMS, Fz %.2f %% m g RMS (max %.2f from 120 s), Fx %.2f %% m g "
           "RMS, ax %.3f m/s^2 RMS, brake %.1f %% of its peak %.0f N RMS\n",
           r.vx_max, 100.0 * (r.dist_e / r.dist_t - 1.0), 100.0 * r.m_max_120, 100.0 * r.m_end,
           sqrt(r.gr_sq / r.n_gr) / deg, 100.0 * sqrt(r.fz_sq / r.n_mov), 100.0 * r.fz_max_120,
           100.0 * sqrt(r.fx_sq / r.n_mov), sqrt(r.ax_sq / r.n_mov),
           100.0 * sqrt(r.fb_sq / fmax(r.n_fb, 1.0)) / r.fb_peak, r.fb_peak);
    CHECK(r.vx_max < 0.15);
    CHECK_NEAR(r.dist_e / r.dist_t, 1.0, 0.003);
    CHECK(r.m_max_120 < 0.03);
    CHECK(fabs(r.m_end) < 0.015);
    CHECK(sqrt(r.gr_sq / r.n_gr) < 0.3 * deg);
    CHECK(sqrt(r.fz_sq / r.n_mov) < 0.015);                /* target 0.5 %: the first seconds carry the params' mass */
    CHECK(r.fz_max_120 < 0.015);
    CHECK(sqrt(r.fx_sq / r.n_mov) < 0.01);
    CHECK(sqrt(r.ax_sq / r.n_mov) < 0.05);
    CHECK(r.n_fb > 0.0 && sqrt(r.fb_sq / r.n_fb) < 0.12 * r.fb_peak);   /* target 8 % (make score: 6.5) */
    CHECK(r.t_switch < 0.0 && r.t_reset < 0.0);   /* no false alarm of the watches */
}

/* Gear losses both ways: the paper's car (its mass known) with a gearbox of 92 %, every
 * braking regenerative (no regeneration limit: no friction brake), so that the model is
 * complete and the brake switch the estimator sees is released throughout. The gearbox passes
 * G eta of the motor's torque while it drives and G / eta while it regenerates (the plant's
 * truth): read at G eta both ways, the regenerative force is 1 / eta^2 = 18 % short, and mass
 * and grade absorb it. Fx against the plant's, motoring and regenerating apart. */
TEST(estimator_gear_losses)
{
    params_t p;
    drive_stats_t r;
    double deg = 3.14159265358979 / 180.0;
    params_defaults(&p);
    p.sensing_pwm_hz = 10000.0;
    p.vehicle_efficiency = 0.92;
    p.road_grade_amplitude_pct = 5.0;
    p.road_grade_period_m = 1500.0;
    if (drive(&p, 0, &r) != 0) {
        return;
    }
    printf("note: gear losses (eta 0.92): Fx %.2f %% m g RMS motoring, %.2f %% regenerating; mass "
           "end %+.2f %%, from 120 s max %.2f %%; grade %.2f deg RMS\n",
           100.0 * sqrt(r.fx_sq_mo / r.n_mo), 100.0 * sqrt(r.fx_sq_rg / r.n_rg), 100.0 * r.m_end,
           100.0 * r.m_max_120, sqrt(r.gr_sq / r.n_gr) / deg);
    CHECK(r.n_mo > 0.0 && r.n_rg > 0.1 * r.n_mov);
    CHECK(sqrt(r.fx_sq_mo / r.n_mo) < 0.01);
    CHECK(sqrt(r.fx_sq_rg / r.n_rg) < 0.01);
    CHECK(fabs(r.m_end) < 0.015);
    CHECK(r.m_max_120 < 0.03);
}

/* How far two runs' estimates are apart from t_from on: mass max (kg), grade RMS (rad), vx max
 * (m/s), brake force RMS (N), Fzf max (N). */
typedef struct {
    double m, gr, vx, fb, fzf;
} trace_diff_t;

static trace_diff_t trace_diff(const drive_stats_t *a, const drive_stats_t *b, double tb,
                               double t_from)
{
    trace_diff_t d = { 0.0, 0.0, 0.0, 0.0, 0.0 };
    double n = 0.0;
    unsigned i;
    for (i = 0; i < a->n_trace && i < b->n_trace; i++) {
        const trace_t *x = &a->trace[i], *y = &b->trace[i];
        if ((double)i * tb >= t_from) {
            d.m = fmax(d.m, fabs(x->m - y->m));
            d.gr += (x->gr - y->gr) * (x->gr - y->gr);
            d.vx = fmax(d.vx, fabs(x->vx - y->vx));
            d.fb += (x->fb - y->fb) * (x->fb - y->fb);
            d.fzf = fmax(d.fzf, fabs(x->fzf - y->fzf));
            n += 1.0;
        }
    }
    d.gr = sqrt(d.gr / fmax(n, 1.0));
    d.fb = sqrt(d.fb / fmax(n, 1.0));
    return d;
}

/* The brake-light switch stuck (est_switch.c) on the real drive with a weaker regeneration
 * (0.8 m/s^2, known to the estimator: friction on more of the built-in profile's stops): stuck
 * pressed from 60 s, stuck released from 30 s, against the run with the switch unknown
 * throughout. FAULT_BRAKE_SWITCH never before the switch sticks; stuck pressed within
 * switch_pressed_s (2 s) of accelerating on the drive (the truth's acceleration beyond
 * 0.25 m/s^2 with a positive tyre force) and so within the 10 s; stuck released within
 * three friction stops (the truth's friction beyond 0.25 m/s^2: lighter friction is within the
 * model's noise, docs/estimator.md), switch_stops (2) of them read. After the fault the
 * estimators run as the unknown run does, but from their own state: the grade and vx follow
 * within seconds; the mass only as it forgets (rls_mass_forgetting 0.9998 per 20 ms update,
 * 100 s of informative driving), and a stuck-pressed switch froze it (as any press does) from
 * the sticking to the fault, while the unknown run went on learning. So: close, not equal. */
TEST(estimator_brake_switch_stuck)
{
    static params_t p;
    static drive_stats_t r, u;
    static trace_t ta[TRACE_MAX], tu[TRACE_MAX];
    const sw_mode_t unknown = { 1, EST_BRAKE_UNKNOWN, 0.0, 0.0, NULL };
    const sw_mode_t pressed = { 1, EST_BRAKE_PRESSED, 60.0, 0.0, NULL };
    const sw_mode_t released = { 1, EST_BRAKE_RELEASED, 30.0, 0.0, NULL };
    const double tb = BG_TASK_DECIM / 10000.0, mg = 1667.5 * 9.81, deg = 3.14159265358979 / 180.0;
    trace_diff_t d;
    real_drive(&p);
    p.brake_regen_decel_mps2 = 0.8;
    u.trace = tu;
    r.trace = ta;
    if (drive_sw(&p, &unknown, &u) != 0 || drive_sw(&p, &pressed, &r) != 0) {
        return;
    }
    CHECK(u.t_switch < 0.0 && u.t_reset < 0.0);
    d = trace_diff(&r, &u, tb, r.t_switch + 30.0);
    printf("note: stuck pressed at 60 s: FAULT_BRAKE_SWITCH at %.2f s after %.2f s of "
           "accelerating; from 30 s later against the switch unknown: mass %.1f kg max, grade "
           "%.3f deg RMS, vx %.4f m/s max, brake %.1f N RMS, Fzf %.2f %% m g max\n", r.t_switch,
           r.acc_s, d.m, d.gr / deg, d.vx, d.fb, 100.0 * d.fzf / mg);
    CHECK(r.t_switch >= 60.0 && r.acc_s <= 2.1);
    CHECK(r.t_reset < 0.0);
    CHECK(d.m < 0.02 * 1667.5 && d.gr < 0.15 * deg && d.vx < 0.01 && d.fb < 20.0 &&
          d.fzf < 0.01 * mg);
    if (drive_sw(&p, &released, &r) != 0) {
        return;
    }
    d = trace_diff(&r, &u, tb, r.t_switch + 10.0);
    printf("note: stuck released at 30 s: FAULT_BRAKE_SWITCH at %.2f s after %u friction stops; "
           "from 10 s later against the switch unknown: mass %.1f kg max, grade %.3f deg RMS, vx "
           "%.4f m/s max, brake %.1f N RMS, Fzf %.2f %% m g max\n", r.t_switch, r.stops, d.m,
           d.gr / deg, d.vx, d.fb, 100.0 * d.fzf / mg);
    CHECK(r.t_switch >= 30.0 && r.stops >= 2u && r.stops <= 3u);
    CHECK(r.t_reset < 0.0);
    CHECK(d.m < 0.02 * 1667.5 && d.gr < 0.15 * deg && d.vx < 0.01 && d.fb < 20.0 &&
          d.fzf < 0.01 * mg);
}
