/* The G474 board's status for gdb and the firmware.
 * g474_init_error: why the board refused its calibration at hal_init (0: it did not). The PWM
 * then never starts and LD2 (PA5) lights; in gdb: `p g474_init_error`.
 * g474_clock_source(): what the PLL runs from after clock_init (hal_init): HSE, or HSI16 when
 * HSE did not become ready in time (a missing or dead crystal, a board whose solder bridges
 * route OSC_IN elsewhere). On HSI16 the board still runs, with the RC oscillator's tolerance on the CAN and
 * UART bit timing; in gdb: `p clock_source`. */
#ifndef G474_STATUS_H
#define G474_STATUS_H

#include <stdint.h>

#define G474_INIT_ADC_BITS 1u   /* adc_bits is not 12, 10, 8 or 6: the ADC cannot convert it */

extern volatile uint32_t g474_init_error;

#define G474_CLOCK_HSE 0u     /* PLL from HSE (the board's 24 MHz crystal) */
#define G474_CLOCK_HSI16 1u   /* fallback: HSERDY timed out, PLL from HSI16 */

uint32_t g474_clock_source(void);

#endif
