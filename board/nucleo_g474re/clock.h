/* The G474 clock tree: HSE (the ST-LINK's 8 MHz MCO) or, failing that, HSI16 -> PLL -> 170 MHz
 * SYSCLK, HCLK, PCLK1 and PCLK2; which one ran is g474_clock_source() (g474_status.h). */
#ifndef CLOCK_H
#define CLOCK_H

#define SYSCLK_HZ 170000000u
/* UM2505: the NUCLEO-G474RE's PF0-OSC_IN gets the ST-LINK's MCO, 8 MHz, by default (no crystal
 * fitted on X3); so HSE is an external clock (bypass), not an oscillator to start. */
#define HSE_HZ 8000000u

void clock_init(void);

#endif
