/* The STM32G474 registers and bits this board uses, named as the reference manual spells them
 * (RM0440, "STM32G4 Series advanced Arm-based 32-bit MCUs"); base addresses from RM0440 section
 * 2.2 "Memory organization", table "STM32G4 series memory map and peripheral register boundary
 * addresses". Only what the board touches is listed. Each block names the RM0440 chapter and
 * register (chapter numbers shift between revisions; titles and register names do not).
 * Registers are structs of volatile words so that every access is one typed load or store. */
#ifndef STM32G474_H
#define STM32G474_H

#include <stddef.h>
#include <stdint.h>

typedef volatile uint32_t reg32_t;

/* --- RCC, RM0440 "Reset and clock control (RCC)", RCC registers (base 0x4002 1000) ------- */
typedef struct {
    reg32_t CR;          /* 0x00 RCC_CR */
    reg32_t ICSCR;       /* 0x04 */
    reg32_t CFGR;        /* 0x08 RCC_CFGR */
    reg32_t PLLCFGR;     /* 0x0C RCC_PLLCFGR */
    reg32_t rsvd0[2];
    reg32_t CIER, CIFR, CICR;          /* 0x18 .. 0x20 */
    reg32_t rsvd1;
    reg32_t AHB1RSTR, AHB2RSTR, AHB3RSTR;  /* 0x28 .. 0x30 */
    reg32_t rsvd2;
    reg32_t APB1RSTR1, APB1RSTR2, APB2RSTR; /* 0x38 .. 0x40 */
    reg32_t rsvd3;
    reg32_t AHB1ENR;     /* 0x48 RCC_AHB1ENR */
    reg32_t AHB2ENR;     /* 0x4C RCC_AHB2ENR */
    reg32_t AHB3ENR;     /* 0x50 */
    reg32_t rsvd4;
    reg32_t APB1ENR1;    /* 0x58 RCC_APB1ENR1 */
    reg32_t APB1ENR2;    /* 0x5C */
    reg32_t APB2ENR;     /* 0x60 RCC_APB2ENR */
    reg32_t rsvd5[9];    /* 0x64 .. 0x84: sleep-mode enables */
    reg32_t CCIPR;       /* 0x88 RCC_CCIPR */
} rcc_t;
#define RCC ((rcc_t *)0x40021000u)

#define RCC_CR_HSION     (1u << 8)
#define RCC_CR_HSIRDY    (1u << 10)
/* HSE bits checked against ST's cmsis_device_g4 stm32g474xx.h: RCC_CR_HSEON_Pos 16,
 * RCC_CR_HSERDY_Pos 17 (HSEBYP, bit 18, stays 0: the board's HSE is a crystal). */
#define RCC_CR_HSEON     (1u << 16)
#define RCC_CR_HSERDY    (1u << 17)
#define RCC_CR_PLLON     (1u << 24)
#define RCC_CR_PLLRDY    (1u << 25)
#define RCC_CFGR_SW_Pos  0u          /* SW[1:0]: 11 = PLL */
#define RCC_CFGR_SWS_Pos 2u          /* SWS[1:0] */
#define RCC_CFGR_SW_PLL  3u
#define RCC_CFGR_HPRE_Pos 4u         /* HPRE[3:0]: 0xxx = /1, 1000 = /2 */
#define RCC_CFGR_HPRE_DIV2 8u
#define RCC_PLLCFGR_PLLSRC_HSI16 2u  /* PLLSRC[1:0] = 10 */
#define RCC_PLLCFGR_PLLSRC_HSE 3u    /* PLLSRC[1:0] = 11 (stm32g474xx.h: RCC_PLLCFGR_PLLSRC_HSE
                                        = 0x3 at _Pos 0, checked) */
#define RCC_PLLCFGR_PLLM_Pos 4u      /* PLLM[3:0]: divide by PLLM + 1 */
#define RCC_PLLCFGR_PLLN_Pos 8u      /* PLLN[6:0]: multiply by PLLN (8..127) */
#define RCC_PLLCFGR_PLLREN (1u << 24)
#define RCC_PLLCFGR_PLLR_Pos 25u     /* PLLR[1:0]: 00 = /2 */
#define RCC_AHB2ENR_GPIOAEN (1u << 0)
#define RCC_AHB2ENR_GPIOBEN (1u << 1)
#define RCC_AHB2ENR_GPIOCEN (1u << 2)
#define RCC_AHB2ENR_ADC12EN (1u << 13)
#define RCC_APB1ENR1_TIM4EN (1u << 2)
#define RCC_APB1ENR1_USART2EN (1u << 17)
#define RCC_APB1ENR1_FDCANEN (1u << 25)
#define RCC_CCIPR_FDCANSEL_Pos 24u   /* FDCANSEL[1:0]: 00 HSE, 01 PLL "Q", 10 PCLK1 */
#define RCC_CCIPR_FDCANSEL_HSE 0u     /* checked: stm32g474xx.h RCC_CCIPR_FDCANSEL_Pos 24,
                                        2 bits; ST's G4 HAL RCC_FDCANCLKSOURCE_HSE = 0 */
#define RCC_CCIPR_FDCANSEL_PCLK1 2u   /* HAL RCC_FDCANCLKSOURCE_PCLK1 = RCC_CCIPR_FDCANSEL_1 */
#define RCC_APB1ENR1_PWREN  (1u << 28)
#define RCC_APB2ENR_TIM1EN  (1u << 11)

/* --- FLASH, RM0440 "Embedded flash memory (FLASH)", FLASH_ACR (base 0x4002 2000) -------- */
#define FLASH_ACR (*(reg32_t *)0x40022000u)
#define FLASH_ACR_LATENCY_Msk 0xFu   /* LATENCY[3:0], wait states */
#define FLASH_ACR_PRFTEN (1u << 8)
#define FLASH_ACR_ICEN   (1u << 9)
#define FLASH_ACR_DCEN   (1u << 10)

/* --- PWR, RM0440 "Power control (PWR)", PWR_CR5 at offset 0x80 (base 0x4000 7000) ------- */
#define PWR_CR5 (*(reg32_t *)0x40007080u)
#define PWR_CR5_R1MODE (1u << 8)     /* 0 = range 1 boost mode (needed above 150 MHz) */

/* --- GPIO, RM0440 "General-purpose I/Os (GPIO)" (A 0x4800 0000, B 0x4800 0400) ----------- */
typedef struct {
    reg32_t MODER;       /* 0x00: 2 bits per pin, 10 = alternate function, 11 = analog */
    reg32_t OTYPER;      /* 0x04 */
    reg32_t OSPEEDR;     /* 0x08: 2 bits per pin, 11 = very high speed */
    reg32_t PUPDR;       /* 0x0C */
    reg32_t IDR, ODR, BSRR, LCKR;
    reg32_t AFR[2];      /* 0x20 AFRL (pins 0-7), 0x24 AFRH (pins 8-15): 4 bits per pin */
} gpio_t;
#define GPIOA ((gpio_t *)0x48000000u)
#define GPIOB ((gpio_t *)0x48000400u)
#define GPIOC ((gpio_t *)0x48000800u)

/* --- Timers: RM0440 "Advanced-control timers (TIM1/TIM8/TIM20)" and "General-purpose
 * timers (TIM2/TIM3/TIM4/TIM5)", which share this layout (TIM1 0x4001 2C00, TIM4 0x4000 0800). */
typedef struct {
    reg32_t CR1;         /* 0x00 */
    reg32_t CR2;         /* 0x04 */
    reg32_t SMCR;        /* 0x08 */
    reg32_t DIER;        /* 0x0C */
    reg32_t SR;          /* 0x10 */
    reg32_t EGR;         /* 0x14 */
    reg32_t CCMR1;       /* 0x18 */
    reg32_t CCMR2;       /* 0x1C */
    reg32_t CCER;        /* 0x20 */
    reg32_t CNT;         /* 0x24 */
    reg32_t PSC;         /* 0x28 */
    reg32_t ARR;         /* 0x2C */
    reg32_t RCR;         /* 0x30 (advanced timers) */
    reg32_t CCR1, CCR2, CCR3, CCR4;  /* 0x34 .. 0x40 */
    reg32_t BDTR;        /* 0x44 (advanced timers) */
    reg32_t CCR5, CCR6;  /* 0x48, 0x4C */
    reg32_t CCMR3;       /* 0x50 */
    reg32_t DTR2;        /* 0x54 */
    reg32_t ECR;         /* 0x58 TIMx_ECR, encoder control (index) */
    reg32_t TISEL;       /* 0x5C */
    reg32_t AF1, AF2;    /* 0x60, 0x64 */
} tim_t;
#define TIM1 ((tim_t *)0x40012C00u)
#define TIM4 ((tim_t *)0x40000800u)

#define TIM_CR1_CEN      (1u << 0)
#define TIM_CR1_CMS_Pos  5u          /* CMS[1:0]: 01 = centre-aligned mode 1 */
#define TIM_CR1_ARPE     (1u << 7)
#define TIM_CR2_MMS2_Pos 20u         /* MMS2[3:0]: 0111 = OC4REF is TRGO2 */
#define TIM_CR2_MMS2_OC4REF 7u
#define TIM_SMCR_SMS_ENC3 3u         /* SMS[3:0] = 0011: encoder mode 3, x4 on TI1 and TI2 */
#define TIM_SMCR_ETF_Pos 8u          /* ETF[3:0]: ETR (index) filter */
#define TIM_EGR_UG       (1u << 0)
#define TIM_CCMR_OC_PE   (1u << 3)   /* OCxPE in the low half of CCMRx, +8 for the high one */
#define TIM_CCMR_OC_M_Pos 4u         /* OCxM[2:0], +8 for the high channel; OCxM[3] unused */
#define TIM_OCM_PWM1     6u          /* active while CNT < CCRx */
#define TIM_OCM_PWM2     7u          /* active while CNT > CCRx (rising edge at CCRx counting up) */
#define TIM_CCMR1_CC1S_TI1 1u        /* CC1S[1:0] = 01: IC1 on TI1 */
#define TIM_CCMR1_CC2S_TI2 (1u << 8) /* CC2S[1:0] = 01: IC2 on TI2 */
#define TIM_CCMR1_IC1F_Pos 4u
#define TIM_CCMR1_IC2F_Pos 12u
#define TIM_CCER_CCxE(ch)  (1u << (4u * ((ch) - 1u)))
#define TIM_CCER_CCxNE(ch) (4u << (4u * ((ch) - 1u)))
#define TIM_BDTR_DTG_Msk 0xFFu       /* DTG[7:0] dead-time generator set-up */
#define TIM_BDTR_OSSR    (1u << 11)
#define TIM_BDTR_MOE     (1u << 15)
#define TIM_ECR_IE       (1u << 0)   /* the index resets the counter */
#define TIM_ECR_IDIR_Pos 1u          /* IDIR[1:0] = 00: in both directions */
#define TIM_ECR_IPOS_Pos 6u          /* IPOS[1:0]: A,B state at which the index acts */

/* --- ADC1 and the ADC1/2 common block, RM0440 "Analog-to-digital converters (ADC)", ADC
 * registers (ADC1 0x5000 0000) and common registers (ADC12 common 0x5000 0300). */
typedef struct {
    reg32_t ISR;         /* 0x00 ADC_ISR */
    reg32_t IER;         /* 0x04 */
    reg32_t CR;          /* 0x08 ADC_CR */
    reg32_t CFGR;        /* 0x0C */
    reg32_t CFGR2;       /* 0x10 */
    reg32_t SMPR1;       /* 0x14: channels 0-9, 3 bits each */
    reg32_t SMPR2;       /* 0x18: channels 10-18 */
    reg32_t rsvd0;
    reg32_t TR1, TR2, TR3;   /* 0x20 .. 0x28 */
    reg32_t rsvd1;
    reg32_t SQR1, SQR2, SQR3, SQR4;  /* 0x30 .. 0x3C */
    reg32_t DR;          /* 0x40 */
    reg32_t rsvd2[2];
    reg32_t JSQR;        /* 0x4C ADC_JSQR */
    reg32_t rsvd3[4];
    reg32_t OFR[4];      /* 0x60 .. 0x6C */
    reg32_t rsvd4[4];
    reg32_t JDR[4];      /* 0x80 .. 0x8C ADC_JDRy */
} adc_t;
#define ADC1 ((adc_t *)0x50000000u)
#define ADC12_CCR (*(reg32_t *)0x50000308u)   /* ADCx_CCR, common control */
#define ADC_CCR_CKMODE_Pos 16u      /* CKMODE[1:0] = 11: synchronous, HCLK / 4 */
#define ADC_ISR_ADRDY (1u << 0)
#define ADC_ISR_JEOS  (1u << 6)
#define ADC_IER_JEOSIE (1u << 6)
#define ADC_CR_ADEN     (1u << 0)
#define ADC_CR_JADSTART (1u << 3)
#define ADC_CR_ADVREGEN (1u << 28)
#define ADC_CR_DEEPPWD  (1u << 29)
#define ADC_CR_ADCALDIF (1u << 30)
#define ADC_CR_ADCAL    (1u << 31)
#define ADC_JSQR_JL_Pos      0u     /* JL[1:0]: conversions - 1 */
#define ADC_JSQR_JEXTSEL_Pos 2u     /* JEXTSEL[4:0]: 01000 = tim1_trgo2 (ADC1/2 injected
                                       trigger table, "Conversion on external trigger") */
#define ADC_JSQR_JEXTSEL_TIM1_TRGO2 8u
#define ADC_JSQR_JEXTEN_Pos  7u     /* JEXTEN[1:0]: 01 = rising edge */
#define ADC_JSQR_JSQ_Pos(n) (9u + (6u * ((n) - 1u)))   /* JSQn[4:0] */
#define ADC_SMP_6_5 1u              /* SMPx[2:0] = 001: 6.5 ADC clock cycles */
#define ADC_CFGR_RES_Pos 3u         /* RES[1:0]: 00 12 bit, 01 10 bit, 10 8 bit, 11 6 bit */
#define ADC_CFGR_RES_Msk (3u << ADC_CFGR_RES_Pos)

/* --- USART2, RM0440 "Universal synchronous/asynchronous receiver transmitter (USART)",
 * USART registers (base 0x4000 4400). */
typedef struct {
    reg32_t CR1;         /* 0x00 */
    reg32_t CR2;         /* 0x04 */
    reg32_t CR3;         /* 0x08 */
    reg32_t BRR;         /* 0x0C */
    reg32_t GTPR, RTOR, RQR;  /* 0x10 .. 0x18 */
    reg32_t ISR;         /* 0x1C */
    reg32_t ICR;         /* 0x20 */
    reg32_t RDR;         /* 0x24 */
    reg32_t TDR;         /* 0x28 */
    reg32_t PRESC;       /* 0x2C */
} usart_t;
#define USART2 ((usart_t *)0x40004400u)
#define USART_CR1_UE     (1u << 0)
#define USART_CR1_TE     (1u << 3)
#define USART_CR1_FIFOEN (1u << 29)
#define USART_ISR_TXFNF  (1u << 7)  /* transmit FIFO not full (TXE when FIFO disabled) */

/* --- FDCAN1, RM0440 "FD controller area network (FDCAN)", FDCAN registers (base 0x4000 6400,
 * the clock divider of all instances at 0x4000 6500) and its message RAM (base 0x4000 A400).
 * The G4's message RAM layout is fixed (RM0440 "Message RAM"), per instance 0x350 bytes:
 * 28 standard filters (1 word each) at 0x000, 8 extended filters (2 words) at 0x070, Rx FIFO 0
 * and 1 (3 elements of 18 words) at 0x0B0 and 0x188, the Tx event FIFO (3 x 2 words) at
 * 0x260, the Tx FIFO/queue (3 elements of 18 words) at 0x278. */
typedef struct {
    reg32_t CREL;        /* 0x000 */
    reg32_t ENDN;        /* 0x004 */
    reg32_t rsvd0;
    reg32_t DBTP;        /* 0x00C data bit timing (FD only) */
    reg32_t TEST;        /* 0x010 */
    reg32_t RWD;         /* 0x014 */
    reg32_t CCCR;        /* 0x018 CC control */
    reg32_t NBTP;        /* 0x01C nominal bit timing and prescaler */
    reg32_t TSCC, TSCV, TOCC, TOCV;   /* 0x020 .. 0x02C */
    reg32_t rsvd1[4];
    reg32_t ECR;         /* 0x040 error counters */
    reg32_t PSR;         /* 0x044 protocol status */
    reg32_t TDCR;        /* 0x048 */
    reg32_t rsvd2;
    reg32_t IR, IE, ILS, ILE;         /* 0x050 .. 0x05C */
    reg32_t rsvd3[8];
    reg32_t RXGFC;       /* 0x080 global filter configuration */
    reg32_t XIDAM, HPMS;              /* 0x084, 0x088 */
    reg32_t rsvd4;
    reg32_t RXF0S, RXF0A, RXF1S, RXF1A;   /* 0x090 .. 0x09C */
    reg32_t rsvd5[8];
    reg32_t TXBC;        /* 0x0C0 Tx buffer configuration */
    reg32_t TXFQS;       /* 0x0C4 Tx FIFO/queue status */
    reg32_t TXBRP;       /* 0x0C8 */
    reg32_t TXBAR;       /* 0x0CC Tx buffer add request */
} fdcan_t;
#define FDCAN1 ((fdcan_t *)0x40006400u)
#define FDCAN_CKDIV (*(reg32_t *)0x40006500u)   /* PDIV[3:0]: 0 = kernel clock / 1 */
#define FDCAN1_RAM 0x4000A400u
#define FDCAN_RAM_TXFQ 0x278u        /* Tx FIFO/queue elements, 18 words each */
#define FDCAN_RAM_ELEM_WORDS 18u
#define FDCAN_TXFQ_N 3u
#define FDCAN_CCCR_INIT (1u << 0)
#define FDCAN_CCCR_CCE  (1u << 1)    /* configuration change enable (with INIT) */
#define FDCAN_CCCR_DAR  (1u << 6)    /* no automatic retransmission */
#define FDCAN_CCCR_FDOE (1u << 8)    /* 0: classic CAN only */
#define FDCAN_CCCR_BRSE (1u << 9)
/* NBTP's fields checked against stm32g474xx.h (_Pos and _Msk): NTSEG2 0x7F at 0, NTSEG1 0xFF
 * at 8, NBRP 0x1FF at 16, NSJW 0x7F at 25; so at most 128, 256, 512 and 128. */
#define FDCAN_NBTP_NTSEG2_Pos 0u     /* NTSEG2[6:0]: phase 2, tq - 1 */
#define FDCAN_NBTP_NTSEG1_Pos 8u     /* NTSEG1[7:0]: prop + phase 1, tq - 1 */
#define FDCAN_NBTP_NBRP_Pos 16u      /* NBRP[8:0]: prescaler - 1 */
#define FDCAN_NBTP_NSJW_Pos 25u      /* NSJW[6:0]: resynchronisation jump width - 1 */
#define FDCAN_RXGFC_ANFE_Pos 2u      /* ANFE[1:0]: non-matching extended frames, 1x = reject */
#define FDCAN_RXGFC_ANFS_Pos 4u      /* ANFS[1:0]: non-matching standard frames, 1x = reject */
#define FDCAN_RXGFC_RRFE (1u << 0)   /* reject remote extended frames */
#define FDCAN_RXGFC_RRFS (1u << 1)   /* reject remote standard frames */
#define FDCAN_RXGFC_F0OM (1u << 9)   /* Rx FIFO 0 mode: 0 blocking (a full FIFO drops the new) */
#define FDCAN_RXGFC_LSS_Pos 16u      /* LSS[4:0]: standard filter elements in use, 0..28 */
#define FDCAN_RXGFC_LSE_Pos 24u      /* LSE[3:0]: extended filter elements in use, 0..8 */
#define FDCAN_RXF0S_F0FL_Pos 0u      /* F0FL[3:0]: Rx FIFO 0 fill level */
#define FDCAN_RXF0S_F0GI_Pos 8u      /* F0GI[1:0]: get index */
#define FDCAN_RXF0S_RF0L (1u << 25)  /* a message lost: the FIFO was full */
#define FDCAN_RXF0A_F0AI_Pos 0u      /* F0AI[2:0]: acknowledge (the last element read) */
#define FDCAN_IR_RF0L (1u << 2)      /* Rx FIFO 0 message lost (write 1 to clear) */
#define FDCAN_RAM_FLSSA 0x000u       /* standard ID filter elements, 1 word each */
#define FDCAN_RAM_RXF0 0x0B0u        /* Rx FIFO 0 elements, 18 words each */
#define FDCAN_RXF0_N 3u
#define FDCAN_SFE_SFT_Pos 30u        /* standard filter element: SFT[1:0], 10 = classic (ID, mask) */
#define FDCAN_SFE_SFEC_Pos 27u       /* SFEC[2:0]: 001 = store in Rx FIFO 0 */
#define FDCAN_SFE_SFID1_Pos 16u      /* SFID1[10:0]: the identifier */
#define FDCAN_SFE_SFID2_Pos 0u       /* SFID2[10:0]: classic: the mask */
#define FDCAN_R0_XTD (1u << 30)      /* Rx element word 0: extended identifier */
#define FDCAN_R0_RTR (1u << 29)      /* remote frame */
#define FDCAN_R0_ID_Pos 18u          /* standard identifier ID[28:18] */
#define FDCAN_R1_DLC_Pos 16u         /* Rx element word 1: DLC[3:0] */
#define FDCAN_TXBC_TFQM (1u << 24)   /* 0: Tx FIFO mode (in order), 1: queue (by identifier) */
#define FDCAN_TXFQS_TFQPI_Pos 16u    /* TFQPI[1:0]: put index */
#define FDCAN_TXFQS_TFQF (1u << 21)  /* Tx FIFO/queue full */
#define FDCAN_PSR_BO (1u << 7)       /* bus off */
#define FDCAN_T0_ID_Pos 18u          /* Tx element word 0: standard identifier ID[28:18] */
#define FDCAN_T1_DLC_Pos 16u         /* Tx element word 1: DLC[3:0]; FDF, BRS = 0: classic */

/* --- Interrupts, RM0440 "Nested vectored interrupt controller (NVIC)", vector table
 * (position = NVIC IRQ number): ADC1_2 is position 18, 102 positions in all. */
#define ADC1_2_IRQN 18u
#define G474_IRQ_COUNT 102u

void ADC1_2_IRQHandler(void);

/* The layouts above, checked against the register offsets RM0440 gives. */
typedef char rm0440_offsets_match[(offsetof(rcc_t, CCIPR) == 0x88u && offsetof(rcc_t, APB2ENR) == 0x60u &&
                                   offsetof(tim_t, BDTR) == 0x44u && offsetof(tim_t, ECR) == 0x58u &&
                                   offsetof(tim_t, RCR) == 0x30u &&
                                   offsetof(adc_t, JSQR) == 0x4Cu && offsetof(adc_t, JDR) == 0x80u &&
                                   offsetof(usart_t, TDR) == 0x28u && offsetof(gpio_t, AFR) == 0x20u &&
                                   offsetof(fdcan_t, CCCR) == 0x18u && offsetof(fdcan_t, PSR) == 0x44u &&
                                   offsetof(fdcan_t, RXGFC) == 0x80u && offsetof(fdcan_t, TXBAR) == 0xCCu &&
                                   offsetof(fdcan_t, RXF0S) == 0x90u && offsetof(fdcan_t, RXF0A) == 0x94u)
                                  ? 1 : -1];

#endif
