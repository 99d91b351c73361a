/* The fault handlers (see fault.h). */
#include "fault.h"

#include <stddef.h>
#include "cortex_m.h"

/* Not cleared by start-up (the .noinit section, outside every copy and zero table, and outside
 * every loadable segment, so that QEMU's reset does not reload it either). */
__attribute__((section(".noinit"))) fault_rec_t fault_record;

/* The linker script's: the lowest 32 bytes of the main stack (32-byte aligned). */
/* NOLINTNEXTLINE(bugprone-reserved-identifier,cert-dcl37-c,cert-dcl51-cpp): linker names */
extern uint32_t __stack_guard[];

void fault_mpu_guard(void)
{
    SCB_SHCSR |= SHCSR_FAULTS_ENA;
    MPU_RNR = 0u;
    MPU_RBAR = (uint32_t)(uintptr_t)__stack_guard;
    MPU_RASR = MPU_RASR_NOACCESS_XN_32B;
    MPU_CTRL = MPU_CTRL_ENABLE_PRIVDEF;
    cpu_dsb();
    cpu_isb();
}

/* The C half, on a fresh stack: exc the exception number (IPSR), pc, lr, xpsr the stacked
 * ones as the assembly half read them (meaningless if the stacking itself faulted). */
__attribute__((noreturn, used)) void fault_entry(uint32_t exc, uint32_t pc, uint32_t lr,
                                                 uint32_t xpsr);
void fault_entry(uint32_t exc, uint32_t pc, uint32_t lr, uint32_t xpsr)
{
    fault_rec_t w = { 0 };
    const uint32_t cfsr = SCB_CFSR;
    w.cause = ((exc & 0x1FFu) == 2u) ? FAULT_CAUSE_WATCHDOG : (exc & 0x1FFu);
    w.cfsr = cfsr;
    w.hfsr = SCB_HFSR;
    w.mmfar = SCB_MMFAR;
    w.bfar = SCB_BFAR;
    if ((cfsr & (CFSR_MSTKERR | CFSR_STKERR)) != 0u) {
        w.flags = FAULT_FLAG_NO_FRAME;   /* pc, lr, xpsr stay 0: nothing was stacked */
    } else {
        w.pc = pc;
        w.lr = lr;
        w.xpsr = xpsr;
    }
    fault_rec_store(&fault_record, &w);
    fault_board_end(w.cause);
}

/* In assembly, before any push: the MPU off (the frame may lie in the guard, and the handler's
 * own reads must not fault again), the stacked PC, LR and xPSR from the stack the exception
 * used (EXC_RETURN bit 2), then the stack pointer back at the top of the main stack, which an
 * overflow has left unusable, and on to the C half. The old frame is read before the new
 * stack can grow over it. */
__attribute__((naked)) void Fault_Handler(void)
{
    __asm__ volatile(
        "    ldr r3, =0xE000ED94\n"   /* MPU_CTRL */
        "    movs r2, #0\n"
        "    str r2, [r3]\n"
        "    dsb\n"
        "    isb\n"
        "    tst lr, #4\n"
        "    ite eq\n"
        "    mrseq r12, msp\n"
        "    mrsne r12, psp\n"
        "    mrs r0, ipsr\n"
        "    ldr r1, [r12, #24]\n"
        "    ldr r2, [r12, #20]\n"
        "    ldr r3, [r12, #28]\n"
        "    ldr r12, =__stack_top\n"
        "    msr msp, r12\n"
        "    isb\n"
        "    b fault_entry\n"
        "    .ltorg\n");
}
