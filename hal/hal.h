/* The contract between the board-independent code (firmware/) and a board: this header is all
 * of hal/. Each board/<name>/ folder implements these functions; host_sim/hal/hal_host.c, the
 * host's board, implements them from a recording so that the host replay drives the observer
 * exactly as the PWM interrupt does. The observer core (the .c files at the top of firmware/)
 * includes no HAL header: only the tasks (firmware/task/), the telemetry sender
 * (firmware/comm/telemetry.c) and the boards' main() use it. */
#ifndef HAL_H
#define HAL_H

#include <stdint.h>
#include "observer.h"

/* Bring up clocks, PWM, ADC, angle sensor and telemetry for the rates in the calibration.
 * The PWM-period interrupt starts only after hal_pwm_task_register(). */
void hal_init(const obs_calib_t *calib);

/* The phase currents of this PWM period, as ADC counts (ia_cnt, ib_cnt, ic_cnt,
 * three_phase of `s`); called from the PWM task only. */
void hal_currents_read(obs_sample_t *s);

/* The rotor mechanical angle of this PWM period in sensor counts, 0 .. 2^angle_bits - 1
 * (encoder, resolver-to-digital converter, or recording). */
uint16_t hal_angle_read(void);

/* The inverter's voltages of this PWM period (va_cnt, vb_cnt, vc_cnt, vdc_cnt, has_v and
 * winding_c16 of `s`): the compare values the modulator was asked for in the period ending at
 * this sample, the DC link and the stator winding temperature; has_v = 0 and winding_c16 =
 * INT16_MIN when the board or the recording has none. Called from the PWM task once per block,
 * after hal_currents_read at the flux estimator's sample (firmware/task/est_task.h
 * EST_TASK_VOLT_PHASE): a board that must latch something every period to know "the period
 * ending at this sample" does it in hal_currents_read (the G474: the compare preloads). */
void hal_voltages_read(obs_sample_t *s);

/* The brake-light switch (the pedal), sampled with this PWM period's converters: read it from
 * the PWM task (on the QEMU board and the host it belongs to the period's sample, so a read
 * from the background loop would depend on timing). A board without the switch wired, or a
 * recording without a `brake` column, gives HAL_BRAKE_UNKNOWN. */
#define HAL_BRAKE_RELEASED 0u
#define HAL_BRAKE_PRESSED  1u
#define HAL_BRAKE_UNKNOWN  2u
uint16_t hal_brake_read(void);

/* `task` runs once per PWM period, from the end-of-conversion interrupt. */
typedef void (*hal_task_fn)(void);
void hal_pwm_task_register(hal_task_fn task);

/* A free-running counter for timing (CPU cycles on a board, samples on the host). */
uint32_t hal_cycles(void);
uint32_t hal_cycles_hz(void);

/* Send telemetry bytes; background loop only (it may wait for the UART). */
void hal_telemetry_write(const uint8_t *buf, uint32_t len);

#endif
