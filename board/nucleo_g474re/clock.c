/* 170 MHz from HSE (or HSI16 as the fallback), in the order RM0440 gives for raising the
 * frequency into range 1 boost mode (PWR chapter, "Dynamic voltage scaling management": "Range 1
 * normal mode to range 1 boost mode"), together with the flash read latency (FLASH chapter,
 * "Read access latency", table of wait states against HCLK: 4 wait states up to 170 MHz in
 * boost mode):
 *   1. AHB prescaler to /2 before raising the frequency,
 *   2. PWR_CR5.R1MODE = 0 (boost; range 1 is the reset range),
 *   3. flash LATENCY = 4 WS (and prefetch, instruction and data caches on), read back,
 *   4. HSE, the board's 24 MHz crystal (clock.h): HSEON, HSERDY awaited for a bounded time.
 *      PLL: HSE 24 MHz / M 6, or on a timeout HSI16 / M 4, = 4 MHz
 *      (input range 2.66..16 MHz) x N 85 = 340 MHz VCO (96..344 MHz) / R 2 = 170 MHz either
 *      way; switch SYSCLK to it,
 *   5. wait at least 1 us, then AHB prescaler back to /1.
 * APB1 and APB2 stay at /1 (reset value): PCLK1 = PCLK2 = 170 MHz, and the timer clocks are
 * 170 MHz too (no x2 when the APB prescaler is 1). Only FDCAN's kernel clock depends on the
 * source (fdcan.c). */
#include "clock.h"
#include "g474_status.h"
#include "stm32g474.h"

#define PLL_M_HSI16 4u
#define PLL_M_HSE 6u
#define PLL_N 85u
/* Both sources give the PLL the same 4 MHz input, so SYSCLK_HZ holds for either. */
typedef char pll_input_is_4mhz[((HSE_HZ / PLL_M_HSE) == (16000000u / PLL_M_HSI16)) ? 1 : -1];
/* HSERDY's wait, in loop turns: each turn (a load from RCC, a test, a count, a compare, two
 * branches) takes at least 4 cycles at HCLK = HSI16 / 2 = 8 MHz, so 200 000 turns are at least
 * 100 ms, ST's HAL's HSE_STARTUP_TIMEOUT, which a crystal's start-up (a few ms) is well
 * within; only a missing or dead crystal waits the whole time. */
#define HSE_READY_TURNS 200000u

static uint32_t clock_source = G474_CLOCK_HSI16;

uint32_t g474_clock_source(void)
{
    return clock_source;
}

/* HSE, the crystal oscillator (HSEBYP stays 0): 1 if it became ready, else 0 with HSE off
 * again. */
static uint32_t hse_start(void)
{
    uint32_t n = 0u;
    uint32_t ok = 1u;
    RCC->CR |= RCC_CR_HSEON;
    while (((RCC->CR & RCC_CR_HSERDY) == 0u) && (n < HSE_READY_TURNS)) {
        n++;
    }
    if ((RCC->CR & RCC_CR_HSERDY) == 0u) {
        ok = 0u;
        RCC->CR &= ~RCC_CR_HSEON;
    }
    return ok;
}

void clock_init(void)
{
    uint32_t i;

    RCC->APB1ENR1 |= RCC_APB1ENR1_PWREN;
    (void)RCC->APB1ENR1;   /* the enable takes effect before PWR is written */

    RCC->CFGR = (RCC->CFGR & ~(0xFu << RCC_CFGR_HPRE_Pos)) | (RCC_CFGR_HPRE_DIV2 << RCC_CFGR_HPRE_Pos);
    PWR_CR5 &= ~PWR_CR5_R1MODE;
    FLASH_ACR = (FLASH_ACR & ~FLASH_ACR_LATENCY_Msk) | 4u | FLASH_ACR_PRFTEN | FLASH_ACR_ICEN |
                FLASH_ACR_DCEN;
    while ((FLASH_ACR & FLASH_ACR_LATENCY_Msk) != 4u) {
    }

    RCC->CR |= RCC_CR_HSION;   /* on since reset; made explicit (SYSCLK until the switch) */
    while ((RCC->CR & RCC_CR_HSIRDY) == 0u) {
    }
    if (hse_start() != 0u) {
        clock_source = G474_CLOCK_HSE;
        RCC->PLLCFGR = RCC_PLLCFGR_PLLSRC_HSE | ((PLL_M_HSE - 1u) << RCC_PLLCFGR_PLLM_Pos) |
                       (PLL_N << RCC_PLLCFGR_PLLN_Pos) | RCC_PLLCFGR_PLLREN;   /* PLLR = 00: /2 */
    } else {
        clock_source = G474_CLOCK_HSI16;
        RCC->PLLCFGR = RCC_PLLCFGR_PLLSRC_HSI16 | ((PLL_M_HSI16 - 1u) << RCC_PLLCFGR_PLLM_Pos) |
                       (PLL_N << RCC_PLLCFGR_PLLN_Pos) | RCC_PLLCFGR_PLLREN;
    }
    RCC->CR |= RCC_CR_PLLON;
    while ((RCC->CR & RCC_CR_PLLRDY) == 0u) {
    }
    RCC->CFGR = (RCC->CFGR & ~(3u << RCC_CFGR_SW_Pos)) | (RCC_CFGR_SW_PLL << RCC_CFGR_SW_Pos);
    while (((RCC->CFGR >> RCC_CFGR_SWS_Pos) & 3u) != RCC_CFGR_SW_PLL) {
    }
    /* >= 1 us at HCLK = 85 MHz: 200 iterations of a loop of at least 3 cycles is > 7 us. */
    for (i = 0; i < 200u; i++) {
        __asm__ volatile("nop");
    }
    RCC->CFGR &= ~(0xFu << RCC_CFGR_HPRE_Pos);
}
