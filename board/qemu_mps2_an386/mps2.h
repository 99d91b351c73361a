/* The peripherals of the MPS2 AN386 image (Cortex-M4, "Application Note AN386", Arm DAI 0386)
 * that the QEMU board uses, as qemu-system-arm -M mps2-an386 models them (hw/arm/mps2.c):
 * the CMSDK APB UART and APB timers, register layouts from the Cortex-M System Design Kit
 * Technical Reference Manual (Arm DDI 0479C), section 4.3 "APB UART" and 4.4 "APB timer".
 * Every CMSDK APB peripheral here is clocked at 25 MHz, as is the CPU (SysTick). */
#ifndef MPS2_H
#define MPS2_H

#include <stdint.h>

#define MPS2_CLK_HZ 25000000u

typedef struct {
    volatile uint32_t DATA;       /* 0x00 */
    volatile uint32_t STATE;      /* 0x04 */
    volatile uint32_t CTRL;       /* 0x08 */
    volatile uint32_t INTSTATUS;  /* 0x0C, write 1 to clear (INTCLEAR) */
    volatile uint32_t BAUDDIV;    /* 0x10, >= 16 */
} cmsdk_uart_t;
#define UART_STATE_TXFULL (1u << 0)
#define UART_STATE_RXFULL (1u << 1)
#define UART_STATE_RXOVR  (1u << 3)   /* write 1 to clear */
#define UART_CTRL_TXEN    (1u << 0)
#define UART_CTRL_RXEN    (1u << 1)

typedef struct {
    volatile uint32_t CTRL;       /* 0x00 */
    volatile uint32_t VALUE;      /* 0x04, counts down at 25 MHz */
    volatile uint32_t RELOAD;     /* 0x08, VALUE after reaching 0: period = RELOAD + 1 */
    volatile uint32_t INTSTATUS;  /* 0x0C, write 1 to clear (INTCLEAR) */
} cmsdk_timer_t;
#define TIMER_CTRL_EN    (1u << 0)
#define TIMER_CTRL_IRQEN (1u << 3)

/* The CMSDK APB watchdog (DDI 0479C section 4.5; qemu's hw/watchdog/cmsdk-apb-watchdog.c, mapped
 * at 0x40008000 by hw/arm/mps2.c, its interrupt wired to the NMI, WDOGCLK the 25 MHz clock):
 * VALUE counts down from LOAD; at 0 the interrupt is raised (INTEN) and VALUE reloads; at 0
 * again with the interrupt still raised, the reset (RESEN). INTCLR clears the interrupt and
 * reloads: the feed. LOCK: any value but the key locks the other registers. */
typedef struct {
    volatile uint32_t LOAD;       /* 0x00 */
    volatile uint32_t VALUE;      /* 0x04 */
    volatile uint32_t CTRL;       /* 0x08 */
    volatile uint32_t INTCLR;     /* 0x0C */
    volatile uint32_t RIS;        /* 0x10 */
    volatile uint32_t MIS;        /* 0x14 */
} cmsdk_wdog_t;
#define WDOG_CTRL_INTEN (1u << 0)
#define WDOG_CTRL_RESEN (1u << 1)
#define WDOG_LOCK  (*(volatile uint32_t *)0x40008C00u)
#define WDOG_UNLOCK_KEY 0x1ACCE551u

#define WDOG   ((cmsdk_wdog_t *)0x40008000u)
#define UART0  ((cmsdk_uart_t *)0x40004000u)
#define UART1  ((cmsdk_uart_t *)0x40005000u)   /* qemu's second -serial */
#define TIMER0 ((cmsdk_timer_t *)0x40000000u)
#define TIMER1 ((cmsdk_timer_t *)0x40001000u)

/* External interrupt numbers (NVIC IRQ n, vector 16 + n). */
#define TIMER0_IRQN 8u
#define TIMER1_IRQN 9u
#define MPS2_IRQ_COUNT 32u

/* The board's handlers (vectors.c). */
void TIMER0_IRQHandler(void);

/* UART0 (the first qemu -serial: telemetry) and UART1 (the second: CAN frames as SLCAN text):
 * blocking byte output, for the background loop only. */
void mps2_uart_init(void);
void mps2_uart_write(cmsdk_uart_t *u, const uint8_t *buf, uint32_t len);

#endif
