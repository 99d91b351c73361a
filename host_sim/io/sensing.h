/* The sensing chain's converters, as the ADC and the angle sensor do it: a physical current or
 * angle to the count the observer gets. The CSV reader converts a physical recording with them
 * (recording.h), the plant simulation makes its counts with them. */
#ifndef SENSING_H
#define SENSING_H

#include <stdint.h>
#include "params.h"

/* Phase current to ADC count: mid-scale 2^(adc_bits-1) is 0 A, 2^(adc_bits-1) counts span
 * current_full_scale_a; rounded to nearest (halves up), clamped to 0 .. 2^adc_bits - 1. */
uint16_t rec_current_to_cnt(const params_t *p, double i_a);
/* Mechanical angle (any turn, either sign) to sensor count: floor(θ/2π · 2^angle_bits),
 * wrapped to 0 .. 2^angle_bits - 1. */
uint16_t rec_angle_to_cnt(const params_t *p, double theta_m_rad);
/* DC-link voltage to ADC count: floor(v · 2^vdc_adc_bits / vdc_full_scale_v + 0.5), clamped to
 * 0 .. 2^vdc_adc_bits - 1 (one count is vdc_full_scale_v / 2^vdc_adc_bits). */
uint16_t rec_vdc_to_cnt(const params_t *p, double vdc_v);
/* A pole voltage reference relative to the DC link's midpoint, v = (duty - 1/2) · vdc_v, to the
 * compare count floor((v / vdc_v + 1/2) · pwm_period_cnt + 0.5). 0, or -1 if vdc_v is not
 * positive or the count falls outside 0 .. pwm_period_cnt (beyond the rails by more than half
 * a count). */
int rec_pole_to_cnt(const params_t *p, double v_pole, double vdc_v, uint16_t *cnt);
/* A winding temperature to 1/16 degC, halves up; -1 outside WINDING_MIN_C .. WINDING_MAX_C. */
int rec_winding_to_c16(double t_c, int16_t *c16);

#endif
