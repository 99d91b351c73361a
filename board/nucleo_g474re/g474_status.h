/* Why the G474 board refused its calibration at hal_init (0: it did not). The PWM then never
 * starts and LD2 (PA5) lights; in gdb: `p g474_init_error`. */
#ifndef G474_STATUS_H
#define G474_STATUS_H

#include <stdint.h>

#define G474_INIT_ADC_BITS 1u   /* adc_bits is not 12, 10, 8 or 6: the ADC cannot convert it */

extern volatile uint32_t g474_init_error;

#endif
