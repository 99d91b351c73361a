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

#endif
