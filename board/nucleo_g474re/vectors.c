/* Vector table of the STM32G474 (ARMv7-M ARM B1.5.3; positions from RM0440, NVIC chapter,
 * vector table): core exceptions, then 102 interrupt positions, of which only ADC1_2
 * (position 18, the end of the injected conversions) is used. The faults and the NMI go to the
 * fault record (board/common/fault.h), then a reset; anything else lands in Default_Handler,
 * which spins until the watchdog resets. */
#include <stdint.h>
#include "cortex_m.h"
#include "fault.h"
#include "stm32g474.h"

void fault_board_end(uint32_t cause)
{
    (void)cause;   /* every one resets: the IWDG has no warning interrupt to wait after */
    SCB_AIRCR = AIRCR_SYSRESETREQ;
    cpu_dsb();
    for (;;) {
    }
}

/* NOLINTNEXTLINE(bugprone-reserved-identifier,cert-dcl37-c,cert-dcl51-cpp): linker names */
extern uint32_t __stack_top[];

#define D Default_Handler
#define D2 D, D
#define D8 D, D, D, D, D, D, D, D
#define D16 D8, D8

__attribute__((section(".isr_vector"), used))
const vector_fn vector_table[16u + G474_IRQ_COUNT] = {
    (vector_fn)(uintptr_t)__stack_top,
    Reset_Handler,
    Fault_Handler,    /* NMI (the clock security system's: HSE failure) */
    Fault_Handler,    /* HardFault */
    Fault_Handler, Fault_Handler, Fault_Handler,   /* MemManage, BusFault, UsageFault */
    0, 0, 0, 0,       /* reserved */
    D, D,             /* SVCall, DebugMonitor */
    0,                /* reserved */
    D, D,             /* PendSV, SysTick */
    D16, D2,          /* positions 0 .. 17 */
    ADC1_2_IRQHandler, /* 18: ADC1 and ADC2 */
    D8, D8, D8, D8, D8, D8, D8, D8, D8, D8, D2, D   /* positions 19 .. 101 */
};
