/* Scenario synthesis: the observer's inputs (phase currents, rotor angle) that make the
 * vehicle model of ../shared/paper/EQUATIONS.md follow a given speed trace, one sample per PWM
 * period. It inverts the model:
 *
 *   v(t), a(t) from the cycle (PCHIP, cycle.h)
 *   -> F: the tractive force that gives a at v, from (17) with the standstill rule of
 *         docs/observer.md (moving: F = M a + m g (sin phi + mu_x) + kair v|v|; at rest and
 *         starting off: F = M a + m g sin phi + mu_x m g cos phi; at rest and staying there:
 *         0 where static friction holds the car (a level road, |tan phi| <= mu_x), else the
 *         grade force m g sin phi, the motor holding the car like a hill-hold)
 *   -> Tm = F Rw / (G eta) -> Psi = Tm / (3P/4)
 *   -> id, iq: id = 0, iq = Psi / lambda_f; or MTPA (Lq > Ld): the least |i| giving Psi
 *   -> wm = v G / Rw; theta_m = G/Rw * distance (the exact integral of the cycle's speed, so the
 *      angle has no accumulated error however long the run); theta_e = (P/2) theta_m
 *   -> ia, ib, ic by inverse Park and inverse (amplitude-invariant) Clarke
 *   -> optional noise, then the ADC range: each phase current is clamped to +-I_fs.
 *
 * Noise: independent Gaussian, `noise_a` A RMS, on each of ia, ib, ic (three draws per sample
 * whether or not ic is recorded, so ia/ib do not change with --three-phase). Generator:
 * splitmix64 seeded with `seed`, a uniform from its top 53 bits, Box-Muller (polar-free form,
 * both values of each pair used). The same seed gives the same stream on every machine, up to
 * the last bit of libm's log/sin/cos.
 *
 * Quantisation is not done here: counts are made by the recording reader (or --raw) with the
 * params' adc_bits, angle_bits and current_full_scale_a (sensing.h). */
#ifndef SCENARIO_H
#define SCENARIO_H

#include <stddef.h>
#include <stdint.h>
#include "params.h"
#include "cycle.h"
#include "faultinj.h"

typedef struct {
    int mtpa;          /* 1: MTPA currents (needs Lq > Ld; Lq == Ld gives id = 0), 0: id = 0 */
    double noise_a;    /* RMS of the noise added to each phase current, A; 0 = none */
    uint64_t seed;     /* noise generator seed */
    fi_t fault;        /* an injected fault (faultinj.h); all-zero = none */
} scen_opts_t;

/* sample flags */
#define SCEN_I_OVER      1u   /* the cycle asks for a phase current beyond +-I_fs (clamped) */
#define SCEN_SPEED_OVER  2u   /* |wm| > max_speed_radps */

typedef struct {
    double t_s;
    /* what the sensors see: noise added, currents clamped to +-I_fs */
    double ia_A, ib_A, ic_A;
    double theta_m_rad;        /* wrapped to [0, 2 pi) (beyond, after an injected index-loss) */
    /* truth (named as in the estimates CSV, host_sim/io/estimates.h) */
    double vx_mps, ax_mps2;    /* the cycle's speed and acceleration */
    double id_A, iq_A, tm_Nm;  /* noise-free, unclamped */
    double wm_radps;
    unsigned flags;            /* SCEN_* */
} scen_sample_t;

/* The model constants the inversion needs (SI). */
typedef struct {
    double m_eff_kg;     /* M = m + delta-m, delta-m = Jtotal G m / (m Rw^2 - Jw) */
    double c_move_n;     /* m g (sin phi + mu_x): grade + rolling while moving */
    double grade_n;      /* m g sin phi */
    double hold_n;       /* mu_x m g cos phi: static threshold at rest */
    double kair_kg_m;    /* 1/2 CD rho A */
    double tm_per_fx_m;  /* Rw / (G eta) */
    double kt;           /* 3P/4 */
    double wm_per_v;     /* G / Rw, rad/m */
    double pole_pairs;   /* P/2 */
} scen_model_t;

typedef struct {
    params_t p;
    scen_model_t m;
    const cycle_t *cycle;   /* not owned; must outlive the iterator */
    scen_opts_t o;
    uint64_t k, n;          /* next sample, number of samples */
    uint64_t rng;
    int have_spare;
    double spare;
} scen_t;

void scen_model(const params_t *p, scen_model_t *m);

/* Samples at t = t_first + k / pwm_hz, k = 0 .. n-1, covering the cycle. Returns 0, or -1 with
 * "key: why" in err (e.g. --mtpa with Lq < Ld). */
int scen_init(scen_t *s, const params_t *p, const cycle_t *c, const scen_opts_t *o, char *err,
              size_t errlen);

uint64_t scen_count(const scen_t *s);

/* The next sample: 1 = `out` filled, 0 = past the end. */
int scen_next(scen_t *s, scen_sample_t *out);

/* The pieces, usable on their own. */
double scen_force_n(const scen_model_t *m, double v_mps, double a_mps2);
/* dq currents giving torque tm_nm (id = 0, or MTPA if `mtpa`, which needs Lq >= Ld). */
void scen_dq_for_torque(const params_t *p, int mtpa, double tm_nm, double *id_A, double *iq_A);
/* Inverse Park + inverse Clarke at electrical angle theta_e. */
void scen_phase_currents(double id_A, double iq_A, double theta_e_rad, double *ia_A, double *ib_A,
                         double *ic_A);

#endif
