/* hal.h on the NUCLEO-G474RE (register level, RM0440; see board/README.md for the pins).
 *
 * PWM: TIM1, centre-aligned mode 1 at pwm_hz: the counter runs 0 -> ARR -> 0 once per PWM
 * period, ARR = f_TIM1 / (PSC + 1) / (2 pwm_hz) (4250 at 20 kHz). TIM1's counter is 16-bit:
 * below 1297 Hz ARR would not fit, so PSC is the smallest prescaler that makes it fit (0 from
 * 1297 Hz up; the params allow 1000 Hz at the least, PSC = 1). CH1..CH3 in PWM mode 1 with their
 * complementary outputs and DEAD_TIME_NS of dead time (TIMx_BDTR.DTG); all three high sides
 * are off around the top of the count, where the low sides conduct and the low-side shunts
 * carry the phase currents.
 * Sampling: CH4 in PWM mode 2 (no pin) with CCR4 = ARR - ADC_LEAD rises just before the top;
 * OC4REF is TRGO2 (TIMx_CR2.MMS2 = 0111) and starts ADC1's injected sequence (JEXTSEL =
 * tim1_trgo2, rising edge), so the sampling window is centred on the counter's top, the
 * middle of the low-side conduction and of the PWM period.
 * ADC1 converts ia (PA0, IN1), ib (PA1, IN2), ic (PB0, IN15) and the DC link (PC0, IN6,
 * Arduino A5, through the power stage's divider: vdc_full_scale_v at VREF+) as one injected
 * sequence; the end-of-injected-sequence interrupt (JEOS, ADC1_2 position 18) runs the
 * registered task.
 * Voltage references: TIM1's repetition counter is 1, so the update event that loads the
 * preloaded CCR1..3 comes only at the top of the count, the sampling instant: the compare
 * values of the period that ends at a sample are the preload values at the sample before.
 * The motor control writes CCR1..3 after this firmware's task in the same interrupt (or in a
 * later one within the period), so hal_voltages_read returns what hal_currents_read read one
 * period ago (it latches them every period; the voltages are read once per block).
 * The handler does nothing else: no waiting, no telemetry.
 * The handler, the converter reads and the task's code are in CCM SRAM (linker script).
 * Brake-light switch: PB5 (Arduino connector D4), a digital input with the
 * internal pull-down (RM0440 GPIOx_PUPDR = 10), high = pedal pressed. The car's 12 V switch
 * line needs a divider or an optocoupler to 3.3 V; an open wire reads as released. */
#include "hal.h"

#include <stddef.h>
#include "angle.h"
#include "clock.h"
#include "cortex_m.h"
#include "fdcan.h"
#include "g474_status.h"
#include "g474_timing.h"
#include "stm32g474.h"

#define DEAD_TIME_NS 500u      /* power-stage dependent: set for the gate driver in use */
#define VDC_CHANNEL 6u         /* ADC1_IN6 = PC0 */
#define ADC_SMP_24_5 3u        /* SMPx[2:0] = 011: 24.5 ADC cycles (576 ns) for the divider */
#define TELEMETRY_BAUD 921600u /* the ST-LINK V3E virtual COM port carries it */

/* ADC: HCLK / 4 = 42.5 MHz, 6.5 cycles of sampling per channel (153 ns; enough for a shunt
 * amplifier's low-impedance output). ADC_LEAD: half of the first channel's sampling window in
 * TIM1 ticks, so that ia is sampled centred on the top of the count. */
#define ADC_CLK_HZ (SYSCLK_HZ / 4u)
#define ADC_LEAD ((SYSCLK_HZ / ADC_CLK_HZ) * 13u / 4u)   /* 6.5 / 2 ADC cycles */

__attribute__((section(".ccm_bss"))) static hal_task_fn task;
volatile uint32_t g474_init_error;

static void pin_mode(gpio_t *port, uint32_t pin, uint32_t mode, uint32_t af)
{
    port->MODER = (port->MODER & ~(3u << (2u * pin))) | (mode << (2u * pin));
    port->OSPEEDR |= 3u << (2u * pin);
    port->AFR[pin / 8u] = (port->AFR[pin / 8u] & ~(0xFu << (4u * (pin % 8u)))) |
                          (af << (4u * (pin % 8u)));
}
#define MODE_AF 2u
#define MODE_ANALOG 3u
#define PULL_DOWN 2u        /* GPIOx_PUPDR: 00 none, 01 pull-up, 10 pull-down */
#define BRAKE_PIN 5u        /* PB5 */

static void brake_init(void)
{
    RCC->AHB2ENR |= RCC_AHB2ENR_GPIOBEN;
    (void)RCC->AHB2ENR;
    GPIOB->PUPDR = (GPIOB->PUPDR & ~(3u << (2u * BRAKE_PIN))) | (PULL_DOWN << (2u * BRAKE_PIN));
    GPIOB->MODER &= ~(3u << (2u * BRAKE_PIN));   /* MODE_INPUT: 00 */
}

/* TIMx_BDTR.DTG for a dead time in ns, t_DTS = 1 / f_TIM1 (CKD = 00). Encodings (RM0440,
 * TIMx_BDTR): 0xxxxxxx: DTG x t_DTS; 10xxxxxx: (64 + x) x 2 t_DTS; 110xxxxx: (32 + x) x 8 t_DTS;
 * 111xxxxx: (32 + x) x 16 t_DTS. Rounded up: never less dead time than asked for. */
static uint32_t dead_time_dtg(uint32_t ns)
{
    uint32_t ticks = (uint32_t)((((uint64_t)ns * SYSCLK_HZ) + 999999999u) / 1000000000u);
    uint32_t dtg;
    if (ticks <= 127u) {
        dtg = ticks;
    } else if (ticks <= (2u * 127u)) {
        dtg = 0x80u | (((ticks + 1u) / 2u) - 64u);
    } else if (ticks <= (8u * 63u)) {
        dtg = 0xC0u | (((ticks + 7u) / 8u) - 32u);
    } else {
        uint32_t t16 = (ticks + 15u) / 16u;
        dtg = 0xE0u | (((t16 > 63u) ? 63u : t16) - 32u);
    }
    return dtg;
}

static void pwm_init(uint32_t pwm_hz)
{
    uint32_t psc = g474_tim1_psc(SYSCLK_HZ, pwm_hz);   /* ARR within 16 bits */
    uint32_t arr = g474_tim1_arr(SYSCLK_HZ, pwm_hz, psc);
    uint32_t lead = ADC_LEAD / (psc + 1u);
    RCC->APB2ENR |= RCC_APB2ENR_TIM1EN;
    (void)RCC->APB2ENR;
    /* CH1 PA8, CH2 PA9, CH3 PA10 (AF6); CH1N PB13, CH2N PB14 (AF6), CH3N PB15 (AF4). */
    pin_mode(GPIOA, 8u, MODE_AF, 6u);
    pin_mode(GPIOA, 9u, MODE_AF, 6u);
    pin_mode(GPIOA, 10u, MODE_AF, 6u);
    pin_mode(GPIOB, 13u, MODE_AF, 6u);
    pin_mode(GPIOB, 14u, MODE_AF, 6u);
    pin_mode(GPIOB, 15u, MODE_AF, 4u);

    TIM1->CR1 = (1u << TIM_CR1_CMS_Pos) | TIM_CR1_ARPE;
    TIM1->RCR = 1u;   /* written before the counter starts: the update at the top only */
    TIM1->PSC = psc;
    TIM1->ARR = arr;
    TIM1->CCMR1 = (TIM_OCM_PWM1 << TIM_CCMR_OC_M_Pos) | TIM_CCMR_OC_PE |
                  (TIM_OCM_PWM1 << (TIM_CCMR_OC_M_Pos + 8u)) | (TIM_CCMR_OC_PE << 8u);
    TIM1->CCMR2 = (TIM_OCM_PWM1 << TIM_CCMR_OC_M_Pos) | TIM_CCMR_OC_PE |
                  (TIM_OCM_PWM2 << (TIM_CCMR_OC_M_Pos + 8u)) | (TIM_CCMR_OC_PE << 8u);
    /* 50 % duty (zero average phase voltage) until a controller writes CCR1..3. */
    TIM1->CCR1 = arr / 2u;
    TIM1->CCR2 = arr / 2u;
    TIM1->CCR3 = arr / 2u;
    TIM1->CCR4 = arr - lead;
    TIM1->CCER = TIM_CCER_CCxE(1u) | TIM_CCER_CCxNE(1u) | TIM_CCER_CCxE(2u) | TIM_CCER_CCxNE(2u) |
                 TIM_CCER_CCxE(3u) | TIM_CCER_CCxNE(3u);
    TIM1->CR2 = TIM_CR2_MMS2_OC4REF << TIM_CR2_MMS2_Pos;
    /* OSSR: the outputs stay driven (inactive) when a channel is disabled while MOE = 1. No
     * break input here: a power stage's fault line goes to BKIN and TIMx_BDTR.BKE. */
    TIM1->BDTR = dead_time_dtg(DEAD_TIME_NS) | TIM_BDTR_OSSR | TIM_BDTR_MOE;
    TIM1->EGR = TIM_EGR_UG;   /* load the preloaded ARR and CCRx */
}

static void adc_init(uint32_t res)
{
    uint32_t i;
    RCC->AHB2ENR |= RCC_AHB2ENR_GPIOAEN | RCC_AHB2ENR_GPIOBEN | RCC_AHB2ENR_GPIOCEN |
                    RCC_AHB2ENR_ADC12EN;
    (void)RCC->AHB2ENR;
    pin_mode(GPIOA, 0u, MODE_ANALOG, 0u);
    pin_mode(GPIOA, 1u, MODE_ANALOG, 0u);
    pin_mode(GPIOB, 0u, MODE_ANALOG, 0u);
    pin_mode(GPIOC, 0u, MODE_ANALOG, 0u);
    ADC12_CCR = (ADC12_CCR & ~(3u << ADC_CCR_CKMODE_Pos)) | (3u << ADC_CCR_CKMODE_Pos);

    /* RM0440 ADC chapter, "ADC deep-power-down mode and ADC voltage regulator": leave deep
     * power-down, enable the regulator, wait t_ADCVREG_STUP (20 us, datasheet). */
    ADC1->CR = 0;
    ADC1->CR = ADC_CR_ADVREGEN;
    for (i = 0; i < ((SYSCLK_HZ / 1000000u) * 20u); i++) {
        __asm__ volatile("nop");
    }
    /* "Calibration": single-ended, with ADEN = 0. */
    ADC1->CR = ADC_CR_ADVREGEN | ADC_CR_ADCAL;
    while ((ADC1->CR & ADC_CR_ADCAL) != 0u) {
    }
    /* ADEN may not be set within 4 ADC clock cycles (16 HCLK) of ADCAL clearing. */
    for (i = 0; i < 16u; i++) {
        __asm__ volatile("nop");
    }
    /* "ADC on-off control": ADEN, then wait for ADRDY. */
    ADC1->ISR = ADC_ISR_ADRDY;
    ADC1->CR = ADC_CR_ADVREGEN | ADC_CR_ADEN;
    while ((ADC1->ISR & ADC_ISR_ADRDY) == 0u) {
    }
    ADC1->CFGR = (ADC1->CFGR & ~ADC_CFGR_RES_Msk) | (res << ADC_CFGR_RES_Pos);   /* ADSTART = 0 */
    ADC1->SMPR1 = (ADC_SMP_6_5 << (3u * 1u)) | (ADC_SMP_6_5 << (3u * 2u)) |
                  (ADC_SMP_24_5 << (3u * VDC_CHANNEL));
    ADC1->SMPR2 = ADC_SMP_6_5 << (3u * (15u - 10u));
    ADC1->JSQR = (3u << ADC_JSQR_JL_Pos) | (ADC_JSQR_JEXTSEL_TIM1_TRGO2 << ADC_JSQR_JEXTSEL_Pos) |
                 (1u << ADC_JSQR_JEXTEN_Pos) | (1u << ADC_JSQR_JSQ_Pos(1u)) |
                 (2u << ADC_JSQR_JSQ_Pos(2u)) | (15u << ADC_JSQR_JSQ_Pos(3u)) |
                 (VDC_CHANNEL << ADC_JSQR_JSQ_Pos(4u));
    ADC1->ISR = ADC_ISR_JEOS;
    ADC1->IER = ADC_IER_JEOSIE;
    ADC1->CR = ADC_CR_ADVREGEN | ADC_CR_ADEN | ADC_CR_JADSTART;   /* now waits for triggers */
}

static void usart_init(void)
{
    RCC->AHB2ENR |= RCC_AHB2ENR_GPIOAEN;
    RCC->APB1ENR1 |= RCC_APB1ENR1_USART2EN;
    (void)RCC->APB1ENR1;
    pin_mode(GPIOA, 2u, MODE_AF, 7u);   /* USART2_TX, to the ST-LINK virtual COM port */
    pin_mode(GPIOA, 3u, MODE_AF, 7u);   /* USART2_RX */
    /* Kernel clock PCLK1 (RCC_CCIPR.USART2SEL = 00, reset value), oversampling by 16:
     * BRR = f_ck / baud (USART chapter, "USART baud rate generation"): 184, 0.25 % fast. */
    USART2->BRR = (SYSCLK_HZ + (TELEMETRY_BAUD / 2u)) / TELEMETRY_BAUD;
    USART2->CR1 = USART_CR1_FIFOEN | USART_CR1_TE | USART_CR1_UE;
}

/* A calibration this board cannot run: say so (g474_init_error, LD2 on PA5 lit) and start
 * neither the ADC nor the PWM, so the power stage never switches. */
static void refuse(uint32_t why)
{
    g474_init_error = why;
    RCC->AHB2ENR |= RCC_AHB2ENR_GPIOAEN;
    (void)RCC->AHB2ENR;
    GPIOA->MODER = (GPIOA->MODER & ~(3u << (2u * 5u))) | (1u << (2u * 5u));
    GPIOA->BSRR = 1u << 5;
}

void hal_init(const obs_calib_t *calib)
{
    uint32_t res = 0;
    clock_init();
    DEMCR |= DEMCR_TRCENA;
    DWT_CYCCNT = 0;
    DWT_CTRL |= DWT_CTRL_CYCCNTENA;
    usart_init();
    fdcan_init();
    if (g474_adc_res(calib->adc_bits, &res) != 0) {
        refuse(G474_INIT_ADC_BITS);
    } else {
        angle_init(calib);
        adc_init(res);
        brake_init();
        pwm_init(calib->pwm_hz);
    }
}

void hal_pwm_task_register(hal_task_fn t)
{
    if (g474_init_error == 0u) {   /* else refused at hal_init: no PWM */
        task = t;
        nvic_enable(ADC1_2_IRQN, 0);
        TIM1->CR1 |= TIM_CR1_CEN;   /* the first trigger comes half a period later */
    }
}

/* The compare values of the period ending at this sample (ccr_period) are the preloads read one
 * period ago (ccr_prev; the file's header comment): latched every period here, in the read
 * the PWM task makes every period, since it reads the voltages only once per block. */
__attribute__((section(".ccm_bss"))) static uint16_t ccr_period[3];

__attribute__((section(".ccm_text"))) void hal_currents_read(obs_sample_t *s)
{
    __attribute__((section(".ccm_bss"))) static uint16_t ccr_prev[3];
    s->ia_cnt = (uint16_t)ADC1->JDR[0];
    s->ib_cnt = (uint16_t)ADC1->JDR[1];
    s->ic_cnt = (uint16_t)ADC1->JDR[2];
    s->three_phase = 1u;
    ccr_period[0] = ccr_prev[0];
    ccr_period[1] = ccr_prev[1];
    ccr_period[2] = ccr_prev[2];
    ccr_prev[0] = (uint16_t)TIM1->CCR1;
    ccr_prev[1] = (uint16_t)TIM1->CCR2;
    ccr_prev[2] = (uint16_t)TIM1->CCR3;
}

__attribute__((section(".ccm_text"))) void hal_voltages_read(obs_sample_t *s)
{
    s->va_cnt = ccr_period[0];
    s->vb_cnt = ccr_period[1];
    s->vc_cnt = ccr_period[2];
    s->vdc_cnt = (uint16_t)ADC1->JDR[3];
    s->has_v = 1u;
    s->winding_c16 = INT16_MIN;   /* no winding sensor on this board */
}

__attribute__((section(".ccm_text"))) uint16_t hal_brake_read(void)
{
    return (uint16_t)((GPIOB->IDR >> BRAKE_PIN) & 1u);
}

__attribute__((section(".ccm_text"))) void ADC1_2_IRQHandler(void)
{
    ADC1->ISR = ADC_ISR_JEOS;   /* write 1 to clear, before the task: a late clear could
                                   swallow the next sequence's flag */
    if (task != NULL) {
        task();
    }
}

uint32_t hal_cycles(void)
{
    return DWT_CYCCNT;
}

uint32_t hal_cycles_hz(void)
{
    return SYSCLK_HZ;
}

void hal_telemetry_write(const uint8_t *buf, uint32_t len)
{
    uint32_t i;
    for (i = 0; i < len; i++) {
        while ((USART2->ISR & USART_ISR_TXFNF) == 0u) {
        }
        USART2->TDR = buf[i];
    }
}
