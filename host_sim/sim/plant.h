/* The powertrain plant: the paper's Matlab/Simulink model of section 3.2 rebuilt in double
 * precision, so that the observer is checked against a model it does not share code with.
 * A driver follows the cycle speed, vector control (MTPA, flux weakening, PI current loops)
 * drives an averaged PWM inverter on a boosted battery, and the PMSM (3)-(7) turns a rigid
 * driveline and the vehicle (17). docs/paper.md is the model's full description.
 *
 * Usage: plant_init() once, then plant_step() once per PWM period with the cycle's speed and
 * acceleration at that instant; each step returns what the converters delivered at the
 * sampling instant and the plant's truth at the same instant, then advances one period. */
#ifndef PLANT_H
#define PLANT_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include "params.h"
#include "estimates.h"
#include "noise.h"
#include "observer.h"
#include "thermal.h"

/* The plant's truth at one sampling instant: every observer signal (SI, est_t fields; flags
 * holds PLANT_F_*) and the rest of the powertrain. */
typedef struct {
    est_t sig;
    double v_cmd_mps;     /* the cycle speed as the driver last read it (driver.rate_hz) */
    double tm_cmd_nm;     /* the driver's torque command, after the envelope */
    double soc;           /* state of charge, fraction */
    double vbat_v;        /* battery terminal voltage, mean over the period that follows */
    double ibat_a;        /* battery current (> 0 discharging), same period */
    double pbat_w;        /* battery terminal power, same period */
    double vd_v, vq_v;    /* inverter output voltage applied over the period that follows */
    /* a real drive (docs/paper.md "A real drive"): */
    double mass_kg;       /* the car's true mass: vehicle.mass_kg + load.payload_kg */
    double grade_rad;     /* road angle at the car's position (vehicle.road_angle_rad + profile) */
    double fbrake_n;      /* friction-brake force at the wheels, >= 0 (opposes the motion); held
                             at rest, what static rolling friction leaves of |drive - grade| */
    double slip;          /* driven wheels' slip ratio (ww Rw - vx) / max(|vx|, |ww Rw|, v_min) */
    double distance_m;    /* distance travelled */
    double brake;         /* the brake-light switch: 1 while the driver presses the pedal */
    /* the motor's temperatures (thermal.h) and its magnet's flux linkage at the magnet's */
    double flux_wb, magnet_c, stator_c;
} plant_truth_t;

/* The recording's plant columns beside the SIGNALS ones: X(plant_truth_t field, column, unit).
 * The flags go in a column "plant_flags". */
#define PLANT_COLUMNS(X)                        \
    X(v_cmd_mps, "v_cmd_mps", "m/s")            \
    X(soc,       "soc",       "-")              \
    X(vbat_v,    "vbat_V",    "V")              \
    X(ibat_a,    "ibat_A",    "A")              \
    X(mass_kg,   "mass_kg",   "kg")             \
    X(grade_rad, "grade_rad", "rad")            \
    X(fbrake_n,  "Fbrake_N",  "N")              \
    X(slip,      "slip",      "-")              \
    X(brake,     "brake",     "-")              \
    X(flux_wb,   "flux_Wb",   "Wb")             \
    X(magnet_c,  "magnet_C",  "degC")           \
    X(stator_c,  "stator_C",  "degC")

#define PLANT_F_STUCK      (1u << 0)  /* vehicle held at rest (static rolling friction, brake) */
#define PLANT_F_TORQUE_LIM (1u << 1)  /* torque command clipped by the torque/power envelope */
#define PLANT_F_VOLT_LIM   (1u << 2)  /* a current regulator's output hit the voltage limit */
#define PLANT_F_FIELD_WEAK (1u << 3)  /* the current reference is in flux weakening */
#define PLANT_F_BATT_LIM   (1u << 4)  /* the battery cannot deliver the power asked */

/* Energy accounts since plant_init, J (docs/paper.md "Energy balance"). */
typedef struct {
    double battery;      /* chemical energy out of the cells, integral of OCV * I */
    double battery_r;    /* internal-resistance loss */
    double boost;        /* DC-DC converter loss */
    double aux;          /* auxiliary load */
    double dc_link;      /* into the inverter, integral of 3/2 (vd id + vq iq) */
    double copper;       /* 3/2 Rs (id^2 + iq^2) */
    double friction;     /* Bm wm^2 */
    double gear;         /* transmission loss (eta < 1) */
    double rolling;      /* work against rolling resistance */
    double air;          /* work against aerodynamic drag */
    double grade;        /* work against the grade (potential energy) */
    double held;         /* kinetic energy removed when the car is stopped within a step */
    double brake;        /* friction brakes: integral of Fbrake |v| */
    double slip;         /* tyre slip: integral of F_tyre (ww Rw - vx) */
} plant_energy_t;

/* Modes for tests and benches; normal driving is PLANT_DRIVE. */
enum {
    PLANT_DRIVE = 0,     /* driver -> torque -> MTPA/FW currents -> PI */
    PLANT_TORQUE = 1,    /* torque command from plant_t.tm_cmd_nm (no driver) */
    PLANT_CURRENT = 2    /* current references from plant_t.id_ref_a, iq_ref_a */
};

typedef struct {
    /* --- constants derived once from the params (plant_init) --- */
    params_t prm;        /* a copy: the converters (sensing.h) take the params */
    double ts_s;
    double ld, lq, inv_ld, inv_lq, rs, flux, pp, kt, bm, jm;   /* the params' (the controller's) */
    double lq_sat_a;     /* plant.lq_sat_a: the q axis saturates (0: linear) */
    double g, eta, rw, m, grav, sin_phi, cos_phi, kair, mu;
    double a1, a2, h;
    double j_rot;        /* all rotating inertia referred to the motor shaft */
    double j_motor;      /* rotor + gearbox/differential, motor side of the gear */
    double j_wheel;      /* axle shafts + wheels, wheel side */
    double jas, jw;
    double m_eff;        /* m + j_rot G^2 / Rw^2, the mass the driver accelerates */
    double v_per_wm;     /* Rw / G */
    double inv_g, inv_rw, inv_eta, inv_axles;   /* 1/G, 1/Rw, 1/eta, 1/(a1 + a2) */
    double inv_jeq[2];   /* inverse inertia seen at the motor, braking [0] / motoring [1] */
    double vmax_v;       /* Vdc / sqrt(3), the linear range of space-vector PWM */
    double imax_a, pmax_w, tmax_nm;
    double kp_d, kp_q, ki_d, ki_q;         /* current PI (ki already times Ts) */
    double kp_v, ki_v;                     /* speed PI, N per m/s and N per m (ki times its period) */
    uint32_t outer_div;                    /* the outer loop runs every outer_div periods */
    int feedforward, three_phase;
    double i_fs_a, adc_mid, amps_per_cnt;  /* ADC: full scale, count of 0 A, A per count */
    double noise_a, offset_a, angle_delay_s, dead_v;
    double angle_lsb_rad;
    double boost_eff, inv_boost_eff, aux_w, cap_as, soc_per_coulomb, ocv_nom_v, ocv_span, rbat, inv_2rbat;
    /* a real drive (docs/paper.md "A real drive"); all off with the defaults */
    double phi0;                           /* vehicle.road_angle_rad */
    const double *grade_x, *grade_pct;     /* the grade profile (not owned), NULL = none */
    size_t grade_n;
    double grade_period_m;                 /* > 0: the profile repeats (the built-in hills) */
    double regen_f_n, regen_p_w, liftoff_f_n;   /* braking: force, power limits; pedal threshold */
    int blend;                             /* friction brakes take what regen may not */
    double slip_c, mu_peak;                /* tyre: slip stiffness, peak mu; slip_c 0 = rigid */
    int rear_drive;
    double patch_mu, patch_x0, patch_x1;   /* a low-mu patch of the road, patch_mu 0 = none */
    double tcs_slip;                       /* the driver's traction control: slip it allows */
    double grade_sx, grade_sg;             /* the profile's distance and grade scales */
    double inv_jw[2];      /* slip: 1 / driveline inertia seen at the motor without the car */

    /* --- state --- */
    uint64_t k;            /* samples so far */
    thermal_t th;          /* the temperatures */
    double flux_m, rs_m;   /* the motor's magnet flux and winding resistance at them */
    double id_a, iq_a, wm_radps, theta_m_rad, soc;
    int stuck, hold;
    double vd_v, vq_v;             /* applied over the current period */
    double vd_next_v, vq_next_v;   /* computed this period, applied the next */
    double vd_ref_v, vq_ref_v;     /* the current period's reference: vd_v, vq_v without the
                                      dead-time error (what the modulator was asked) */
    double th_ref_rad;             /* the electrical angle at the current period's start */
    double xd, xq, xv;             /* PI integrators */
    double iq_mtpa_a;              /* warm start of the MTPA solver */
    double tm_cmd_hold_nm, id_ref_hold_a, iq_ref_hold_a;   /* outer loop's outputs, held */
    unsigned outer_flags;
    double vbat_v, ibat_a, pbat_w;
    double x_m;            /* distance travelled */
    double vx_mps;         /* the car's speed: wm Rw / G without slip, its own state with it */
    double fb_n;           /* friction-brake force (>= 0) the driver asks, held like the torque */
    double fb_hold_n;
    int brake_sw;          /* the pedal: 1 pressed */
    noise_t noise;         /* the current sensors' */
    plant_energy_t e;
    double stored0_j;              /* plant_stored_energy() when the accounts were zeroed */

    /* --- inputs of the test modes --- */
    int mode;
    double tm_cmd_nm, id_ref_a, iq_ref_a;
    int lock_speed;        /* 1: the rotor speed is held (a dynamometer), mechanics frozen */
} plant_t;

/* Check the params the plant needs beyond params_validate and derive its constants; the
 * vehicle starts at rest. 0, or -1 with "key: why" in err. */
int plant_init(plant_t *pl, const params_t *p, char *err, size_t errlen);

/* The grade profile: grade_pct[i] (%) at distance x_m[i] (increasing), linear in between and
 * constant beyond the ends; the arrays are not copied (keep them alive). Replaces the built-in
 * hills of road.grade_amplitude_pct (an error if that is not 0: "key: why" in err). */
int plant_set_grade(plant_t *pl, const double *x_m, const double *grade_pct, size_t n,
                    char *err, size_t errlen);

/* The road angle at distance x_m: vehicle.road_angle_rad + atan(grade / 100). */
double plant_grade_rad(const plant_t *pl, double x_m);

/* The tyre's friction coefficient at slip ratio `slip`: peak_mu tanh(C slip / peak_mu). */
double plant_tyre_mu(const plant_t *pl, double slip);

/* One PWM period: sample the sensors (`s`: the currents, the angle, and the voltages: the
 * pole-voltage references of the period that ends now and the DC link, has_v = 1; no winding
 * sensor, winding_c16 = INT16_MIN) and the truth (`tr`, may be NULL) at t = k Ts, run the
 * driver and current control on the samples, integrate the plant to (k+1) Ts. */
void plant_step(plant_t *pl, double v_cmd_mps, double a_cmd_mps2, obs_sample_t *s, plant_truth_t *tr);

/* 1 if the next plant_step() runs the outer loop (driver and current references, at
 * driver.rate_hz): only then are its cycle speed and acceleration used. */
int plant_outer_due(const plant_t *pl);

/* The mechanics of the plant (rigid driveline, docs/paper.md) for given currents and speed:
 * fills the est_t fields other than vx (= wm Rw / G) without touching the state. `stuck`
 * evaluates the vehicle held at rest. Independent of the observer's closed forms. */
void plant_mechanics(const plant_t *pl, double id_a, double iq_a, double wm_radps, int stuck, est_t *out);

/* The current references for a torque at a rotor speed: MTPA, then flux weakening within
 * margin * Vdc/sqrt(3), within the current limit. Returns PLANT_F_FIELD_WEAK or 0. */
unsigned plant_current_ref(plant_t *pl, double tm_nm, double wm_radps, double *id_a, double *iq_a);

/* Torque the MTPA trajectory gives at current amplitude is_a (>= 0). */
double plant_mtpa_torque(const plant_t *pl, double is_a);

/* The motor's flux map at thermal.flux_ref_temp_c (its saturation, the magnet at delivery), as
 * a CSV: header id_A,iq_A,psid_Wb,psiq_Wb, then id from -current_max_a to 0 (outer loop) and
 * iq from -current_max_a to +current_max_a (inner), in steps of current_max_a / 12. 0, or -1 on
 * a write error. */
int plant_write_flux_map(const plant_t *pl, FILE *f);

/* The motor's maximum torque for params p: the MTPA torque at plant.current_max_a (what the
 * drive's torque envelope allows); NAN if the params are not a plant's (plant_init fails). */
double plant_max_torque_nm(const params_t *p);

/* Battery open-circuit voltage at a state of charge. */
double plant_ocv(const plant_t *pl, double soc);

/* Kinetic (vehicle and rotating parts) plus magnetic energy stored now, J. */
double plant_stored_energy(const plant_t *pl);

/* Zero the energy accounts here (e.g. after setting a starting speed by hand). */
void plant_energy_reset(plant_t *pl);

/* Energy balance since the accounts were zeroed: the cells' energy minus every loss, the work
 * against the resistances and the change of stored energy (0 for a consistent model), J. */
double plant_energy_residual_j(const plant_t *pl);

#endif
