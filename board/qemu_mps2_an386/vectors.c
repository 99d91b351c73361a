/* The vector table of the QEMU board (ARMv7-M ARM B1.5.3): core exceptions, then the 32
 * CMSDK interrupts, of which only TIMER0 is used. A HardFault ends the run with status 3
 * (the semihosting host is always there on this board), so a test never hangs on a fault. */
#include <stdint.h>
#include "cortex_m.h"
#include "mps2.h"
#include "semihost.h"

/* NOLINTNEXTLINE(bugprone-reserved-identifier,cert-dcl37-c,cert-dcl51-cpp): linker names */
extern uint32_t __stack_top[];

void HardFault_Handler(void)
{
    sh_write0("qemu_mps2_an386: HardFault, CFSR=");
    sh_put_u32(SCB_CFSR);
    sh_write0(" HFSR=");
    sh_put_u32(SCB_HFSR);
    sh_write0("\n");
    sh_exit(3);
}

/* The replay image defines the real one; the bring-up image has no interrupt. */
__attribute__((weak)) void TIMER0_IRQHandler(void)
{
    Default_Handler();
}

#define D Default_Handler
#define D8 D, D, D, D, D, D, D, D

__attribute__((section(".isr_vector"), used))
const vector_fn vector_table[16u + MPS2_IRQ_COUNT] = {
    (vector_fn)(uintptr_t)__stack_top,
    Reset_Handler,
    NMI_Handler,
    HardFault_Handler,
    D, D, D,          /* MemManage, BusFault, UsageFault: escalate to HardFault when disabled */
    0, 0, 0, 0,       /* reserved */
    D, D,             /* SVCall, DebugMonitor */
    0,                /* reserved */
    D, D,             /* PendSV, SysTick */
    /* IRQ 0..7: UART0..UART2 RX/TX, GPIO */
    D8,
    /* IRQ 8: TIMER0 (the PWM-rate interrupt), 9: TIMER1 (free-running, no interrupt) */
    TIMER0_IRQHandler, D, D, D, D, D, D, D,
    D8, D8
};
