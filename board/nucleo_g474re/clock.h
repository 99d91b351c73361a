/* The G474 clock tree: HSI16 -> PLL -> 170 MHz SYSCLK, HCLK, PCLK1 and PCLK2. */
#ifndef CLOCK_H
#define CLOCK_H

#define SYSCLK_HZ 170000000u

void clock_init(void);

#endif
