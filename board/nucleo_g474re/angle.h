/* The rotor-angle sensor behind hal_angle_read() (hal.h): the board builds one implementation,
 * chosen by ANGLE in board.mk. angle_encoder.c is a quadrature encoder with index on TIM4; a
 * resolver-to-digital converter would be angle_rdc.c with the same two functions (see
 * board/README.md, "Rotor angle"). The observer only ever sees counts 0 .. 2^angle_bits - 1
 * per mechanical turn, read in the PWM interrupt. */
#ifndef ANGLE_H
#define ANGLE_H

#include "observer.h"

/* Set up the sensor for 2^calib->angle_bits counts per mechanical turn. */
void angle_init(const obs_calib_t *calib);

#endif
