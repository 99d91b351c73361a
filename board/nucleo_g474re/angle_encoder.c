/* Rotor angle from an incremental encoder with index on TIM4 (RM0440, general-purpose timers
 * TIM2/3/4/5: "Encoder interface mode" and "Encoder index"): A on PB6 (TIM4_CH1), B on PB7
 * (TIM4_CH2), index Z on PB3 (TIM4_ETR), all alternate function 2.
 *
 * Encoder mode 3 counts every edge of A and B (x4), up or down with the direction, so an
 * encoder of 2^(angle_bits - 2) lines gives the 2^angle_bits counts per turn the calibration
 * expects (1024 lines for the default 12 bits). ARR = 2^angle_bits - 1 wraps the count once
 * per turn, and the index (TIMx_ECR.IE) resets it to 0 (to ARR when counting down) at the same
 * mechanical position on every turn, so a miscounted edge lasts at most until the next index
 * and the count is an absolute angle from the first index on. Before the first index after
 * reset the count is relative to the power-on position; the observer's PLL re-locks when the
 * index moves it (docs/observer.md, "jump").
 *
 * The read is one register load in the interrupt; the count is sampled a few hundred ns after
 * the current samples (the ADC conversion time), an angle error of omega x 1 us, 1 mrad at
 * 1000 rad/s, well below one count (1.5 mrad). */
#include "angle.h"
#include "hal.h"
#include "stm32g474.h"

/* Digital filters (TIMx_CCMR1 ICxF, TIMx_SMCR ETF): 0011 = 8 samples at f_CK_INT, 47 ns at
 * 170 MHz: rejects glitches shorter than that, passes 4x edges up to ~10 MHz. */
#define ENC_FILTER 3u

static void pin_af2(uint32_t pin)
{
    GPIOB->MODER = (GPIOB->MODER & ~(3u << (2u * pin))) | (2u << (2u * pin));
    GPIOB->AFR[pin / 8u] = (GPIOB->AFR[pin / 8u] & ~(0xFu << (4u * (pin % 8u)))) |
                           (2u << (4u * (pin % 8u)));
}

void angle_init(const obs_calib_t *calib)
{
    RCC->AHB2ENR |= RCC_AHB2ENR_GPIOBEN;
    RCC->APB1ENR1 |= RCC_APB1ENR1_TIM4EN;
    (void)RCC->APB1ENR1;
    pin_af2(6u);
    pin_af2(7u);
    pin_af2(3u);

    TIM4->CR1 = 0;
    TIM4->CCMR1 = TIM_CCMR1_CC1S_TI1 | TIM_CCMR1_CC2S_TI2 | (ENC_FILTER << TIM_CCMR1_IC1F_Pos) |
                  (ENC_FILTER << TIM_CCMR1_IC2F_Pos);
    TIM4->CCER = 0;   /* both inputs non-inverted */
    TIM4->SMCR = TIM_SMCR_SMS_ENC3 | (ENC_FILTER << TIM_SMCR_ETF_Pos);
    /* Index in both directions (IDIR = 00), at A = B = 0 (IPOS = 00): set IPOS (at
     * TIM_ECR_IPOS_Pos) to the encoder's gating. */
    TIM4->ECR = TIM_ECR_IE;
    TIM4->PSC = 0;
    TIM4->ARR = (1u << calib->angle_bits) - 1u;
    TIM4->CNT = 0;
    TIM4->EGR = TIM_EGR_UG;
    TIM4->CR1 = TIM_CR1_CEN;
}

__attribute__((section(".ccm_text"))) uint16_t hal_angle_read(void)
{
    return (uint16_t)TIM4->CNT;
}
