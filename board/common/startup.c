/* Reset for every board: enable the FPU, copy initialised data from flash, zero the rest, call
 * main(). What to copy and what to zero comes from two tables the linker script builds
 * (linker/<board>.ld, "copy table" and "zero table"), so a board with several RAM regions
 * (the G474's CCM SRAM) needs no code of its own here. */
#include <stdint.h>
#include "cortex_m.h"

/* From the linker script: {load address, start, end} triples and {start, end} pairs, and the
 * addresses to read once before the first write (Reset_Handler, below). */
/* NOLINTNEXTLINE(bugprone-reserved-identifier,cert-dcl37-c,cert-dcl51-cpp): linker names */
extern const uint32_t __copy_table_start[], __copy_table_end[];
/* NOLINTNEXTLINE(bugprone-reserved-identifier,cert-dcl37-c,cert-dcl51-cpp): linker names */
extern const uint32_t __zero_table_start[], __zero_table_end[];

/* The reset's C part: runs on the stack the vector table set. */
__attribute__((noreturn, used)) void startup_c(void);
void startup_c(void)
{
    const uint32_t *t;

    /* Before any FP instruction, or it faults with NOCP (ARMv7-M ARM B3.2.20). Nothing below
     * needs it, but main() may use it. */
    SCB_CPACR |= CPACR_CP10_CP11_FULL;
    cpu_dsb();
    cpu_isb();

    for (t = __copy_table_start; t < __copy_table_end; t = &t[3]) {
        const uint32_t *src = (const uint32_t *)t[0];
        uint32_t *dst = (uint32_t *)t[1];
        uint32_t *end = (uint32_t *)t[2];
        while (dst < end) {
            *dst = *src;
            dst++;
            src++;
        }
    }
    for (t = __zero_table_start; t < __zero_table_end; t = &t[2]) {
        uint32_t *dst = (uint32_t *)t[0];
        uint32_t *end = (uint32_t *)t[1];
        while (dst < end) {
            *dst = 0;
            dst++;
        }
    }
    (void)main();
    for (;;) {
        cpu_wfi();
    }
}

/* The STM32G474's SRAM write-error erratum (ES0430, as the G474 board's issue cites it): a dummy
 * read of each SRAM block after reset, before the first write to any of them. In assembly,
 * because a C function may save registers on the stack (a write to CCM SRAM) before its first
 * statement; the addresses come from the linker script (none on a board without the erratum). */
__attribute__((naked)) void Reset_Handler(void)
{
    __asm__ volatile(
        "    ldr r0, =__sram_touch_start\n"
        "    ldr r1, =__sram_touch_end\n"
        "1:  cmp r0, r1\n"
        "    bhs 2f\n"
        "    ldr r2, [r0], #4\n"
        "    ldr r2, [r2]\n"
        "    b 1b\n"
        "2:  b startup_c\n"
        "    .ltorg\n");
}

void Default_Handler(void)
{
    for (;;) {
    }
}

/* Weak, so that a board can report faults its own way (the QEMU board exits with a status). */
void NMI_Handler(void) __attribute__((weak, alias("Default_Handler")));
void HardFault_Handler(void) __attribute__((weak, alias("Default_Handler")));
