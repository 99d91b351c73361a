/* The plant's temperatures ([thermal], docs/paper.md "Temperatures"): two lumped first-order
 * nodes driven by the motor's losses, the rotor (the magnet) and the stator winding, and the
 * winding's sensor (a first-order lag and Gaussian noise). The plant turns them into the
 * magnet's flux and the winding's resistance (plant.c); with [thermal] model = 0 neither
 * moves: the motor is held at its reference temperatures. */
#ifndef THERMAL_H
#define THERMAL_H

#include "noise.h"
#include "params.h"

typedef struct {
    int on;                     /* [thermal] model */
    double magnet_c, winding_c; /* the nodes' temperatures */
    double sensor_c;            /* the winding sensor's reading before its noise */
    /* constants: per-period decay factors and gains (T += (T_amb + R P - T) Ts / tau) */
    double ts_s, amb_c, a_m, r_m, a_w, r_w, a_s, cu_share, k_fe, noise_c;
    noise_t noise;              /* the winding sensor's */
} thermal_t;

/* The temperatures at the start (the reference ones with model = 0). */
void thermal_init(thermal_t *th, const params_t *p);

/* One PWM period with these losses: the copper's (W) and the rotor speed (its iron and magnet
 * losses, thermal.iron_loss_w_per_radps2 wm^2). Nothing moves with model = 0. */
void thermal_step(thermal_t *th, double p_cu_w, double wm_radps);

/* The rotor's losses at speed wm and copper loss p_cu (what heats the magnet), W. */
double thermal_rotor_loss_w(const thermal_t *th, double p_cu_w, double wm_radps);

/* The winding sensor's reading now (lag and noise), degC; draws one noise sample. */
double thermal_sensor_c(thermal_t *th);

#endif
