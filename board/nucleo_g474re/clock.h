/* The G474 clock tree: HSE (the board's 24 MHz crystal) or, failing that, HSI16 -> PLL -> 170 MHz
 * SYSCLK, HCLK, PCLK1 and PCLK2; which one ran is g474_clock_source() (g474_status.h). */
#ifndef CLOCK_H
#define CLOCK_H

#define SYSCLK_HZ 170000000u
/* The NUCLEO-G474RE (MB1367) carries a 24 MHz crystal for HSE, as the board ports of two
 * independent projects have it (HSE_VALUE 24 MHz, crystal mode, PLL M 6 for 170 MHz); the
 * ST-LINK's MCO is not its default. Not yet seen on a board here (board/README.md). */
#define HSE_HZ 24000000u

void clock_init(void);

#endif
