/* The G474 board's rate and resolution arithmetic, without registers, so that the host's unit
 * tests check it (tests/test_can.c, "g474_*").
 *
 * TIM1 (RM0440 "Advanced-control timers"): the counter and ARR are 16 bits (20 only with
 * dithering, not used). Centre-aligned, a PWM period is 2 ARR ticks of f / (PSC + 1); at
 * 170 MHz and PSC = 0, ARR = 85e6 / pwm_hz exceeds 0xFFFF below 1297.0 Hz. So PSC is the
 * smallest prescaler that brings ARR within 16 bits.
 * ADC (RM0440 ADC_CFGR.RES): 12, 10, 8 or 6 bits (00, 01, 10, 11); more needs oversampling,
 * which the board does not set up. */
#ifndef G474_TIMING_H
#define G474_TIMING_H

#include <stdint.h>

static inline uint32_t g474_tim1_psc(uint32_t tim_hz, uint32_t pwm_hz)
{
    return (tim_hz / (2u * pwm_hz) - 1u) / 0xFFFFu;
}

static inline uint32_t g474_tim1_arr(uint32_t tim_hz, uint32_t pwm_hz, uint32_t psc)
{
    return tim_hz / (psc + 1u) / (2u * pwm_hz);
}

/* RES for `bits`: 0, or -1 if the ADC cannot convert that resolution. */
static inline int g474_adc_res(uint32_t bits, uint32_t *res)
{
    int rc = -1;
    if ((bits <= 12u) && (bits >= 6u) && ((bits % 2u) == 0u)) {
        *res = (12u - bits) / 2u;
        rc = 0;
    }
    return rc;
}

#endif
