/* The vector table of the QEMU board (ARMv7-M ARM B1.5.3): core exceptions, then the 32
 * CMSDK interrupts, of which only TIMER0 is used. The faults and the NMI (the watchdog's
 * warning) go to the record (board/common/fault.h); the boot after reports it and ends the run
 * with status 3 (selftest.c), so that a test never hangs on a fault. */
#include <stdint.h>
#include "cortex_m.h"
#include "fault.h"
#include "mps2.h"

/* NOLINTNEXTLINE(bugprone-reserved-identifier,cert-dcl37-c,cert-dcl51-cpp): linker names */
extern uint32_t __stack_top[];

void fault_board_end(uint32_t cause)
{
    if (cause != FAULT_CAUSE_WATCHDOG) {
        SCB_AIRCR = AIRCR_SYSRESETREQ;   /* qemu: a system reset, which keeps .noinit */
        cpu_dsb();
    }
    for (;;) {
        /* the watchdog's warning: its second expiry resets */
    }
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
    Fault_Handler,    /* NMI: the watchdog's interrupt on this board */
    Fault_Handler,    /* HardFault */
    Fault_Handler, Fault_Handler, Fault_Handler,   /* MemManage, BusFault, UsageFault */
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
