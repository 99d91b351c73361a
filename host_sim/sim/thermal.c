/* The plant's temperatures (thermal.h). Each node is T' = (T_amb + R P - T) / tau: R (K/W) the
 * steady rise per watt, tau its time constant, integrated per PWM period by the exact decay
 * of a held input, T += (T_amb + R P - T) (1 - e^(-Ts / tau)). */
#include "thermal.h"

#include <math.h>

/* 1 - e^(-Ts / tau): the share of the gap a first-order node closes in one period. */
static double decay(double ts_s, double tau_s)
{
    return -expm1(-ts_s / tau_s);
}

void thermal_init(thermal_t *th, const params_t *p)
{
    th->on = p->thermal_model != 0.0;
    th->ts_s = 1.0 / p->sensing_pwm_hz;
    th->amb_c = p->thermal_ambient_c;
    th->magnet_c = th->on ? p->thermal_magnet_init_c : p->thermal_flux_ref_temp_c;
    th->winding_c = th->on ? p->thermal_winding_init_c : p->thermal_rs_ref_temp_c;
    th->sensor_c = th->winding_c;
    th->a_m = decay(th->ts_s, p->thermal_magnet_tau_s);
    th->a_w = decay(th->ts_s, p->thermal_winding_tau_s);
    th->a_s = p->thermal_sensor_lag_s > 0.0 ? decay(th->ts_s, p->thermal_sensor_lag_s) : 1.0;
    th->r_m = p->thermal_magnet_r_k_per_w;
    th->r_w = p->thermal_winding_r_k_per_w;
    th->cu_share = p->thermal_magnet_cu_share;
    th->k_fe = p->thermal_iron_loss_w_per_radps2;
    th->noise_c = p->thermal_sensor_noise_c;
    noise_seed(&th->noise, (uint64_t)p->plant_noise_seed + 0x7e4d1ull);
}

double thermal_rotor_loss_w(const thermal_t *th, double p_cu_w, double wm_radps)
{
    return th->k_fe * wm_radps * wm_radps + th->cu_share * p_cu_w;
}

void thermal_step(thermal_t *th, double p_cu_w, double wm_radps)
{
    if (th->on) {
        th->magnet_c += (th->amb_c + th->r_m * thermal_rotor_loss_w(th, p_cu_w, wm_radps)
                         - th->magnet_c) * th->a_m;
        th->winding_c += (th->amb_c + th->r_w * p_cu_w - th->winding_c) * th->a_w;
        th->sensor_c += (th->winding_c - th->sensor_c) * th->a_s;
    }
}

double thermal_sensor_c(thermal_t *th)
{
    return th->sensor_c + th->noise_c * noise_gauss(&th->noise);
}
