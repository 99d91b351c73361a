/* NUCLEO-G474RE: STM32G474RET6, Cortex-M4F at 170 MHz. Memory from the datasheet (DS12288,
 * section 3.5 "Embedded SRAM" / 3.4 "Embedded flash memory") and RM0440 section 2.2 "Memory
 * organization" (Table 3, STM32G4 memory map):
 *   flash     512 KB at 0x08000000 (boot alias at 0x00000000), 4 wait states at 170 MHz
 *   SRAM1      80 KB at 0x20000000, SRAM2 16 KB at 0x20014000 (contiguous: one 96 KB region)
 *   CCM SRAM   32 KB at 0x10000000 (also at 0x20018000), on the I-bus and D-bus: zero wait
 *              states for both code and data, so the PWM interrupt runs there.
 * CCM SRAM is split into a code part and a data part so that no region is both writable and
 * executable. No heap: nothing may define or use one. */
MEMORY
{
    FLASH    (rx) : ORIGIN = 0x08000000, LENGTH = 512K
    CCM_CODE (rx) : ORIGIN = 0x10000000, LENGTH = 16K
    CCM_DATA (rw) : ORIGIN = 0x10004000, LENGTH = 16K
    SRAM     (rw) : ORIGIN = 0x20000000, LENGTH = 96K
}

/* Main stack, explicit, in CCM SRAM: the interrupt's frames are zero-wait too. */
STACK_SIZE = 2K;

ENTRY(Reset_Handler)

SECTIONS
{
    .isr_vector : ALIGN(4)
    {
        KEEP(*(.isr_vector))
    } > FLASH

    /* The interrupt's code: the observer core, the PWM task and what the board marks
     * .ccm_text (its ISR and converter reads), and the core's constant tables (sin/cos), so
     * that no load of the step waits for flash. Listed before .text and .rodata so that these
     * input sections land here. Copied from flash at reset. The calibration (gen/calib.o)
     * stays in flash, as do the estimators (firmware/est*.c: the background task's, not the
     * interrupt's). An ld wildcard matches across folders: firmware/task/ and firmware/comm/ are
     * excluded from the core's patterns, and only the PWM task is named. */
    .ccm_text : ALIGN(4)
    {
        EXCLUDE_FILE(*/obj/firmware/est*.o */obj/firmware/task/*.o */obj/firmware/comm/*.o) */obj/firmware/*.o(.text .text.* .rodata .rodata.*)
        */obj/firmware/task/pwm_task.o(.text .text.*)
        *(.ccm_text .ccm_text.*)
        . = ALIGN(4);
    } > CCM_CODE AT > FLASH

    .text : ALIGN(4)
    {
        *(.text .text.*)
    } > FLASH

    .rodata : ALIGN(4)
    {
        *(.rodata .rodata.*)
        . = ALIGN(4);
        __copy_table_start = .;
        LONG(LOADADDR(.ccm_text)) LONG(ADDR(.ccm_text)) LONG(ADDR(.ccm_text) + SIZEOF(.ccm_text))
        LONG(LOADADDR(.ccm_data)) LONG(ADDR(.ccm_data)) LONG(ADDR(.ccm_data) + SIZEOF(.ccm_data))
        LONG(LOADADDR(.data)) LONG(ADDR(.data)) LONG(ADDR(.data) + SIZEOF(.data))
        __copy_table_end = .;
        __zero_table_start = .;
        LONG(ADDR(.ccm_bss)) LONG(ADDR(.ccm_bss) + SIZEOF(.ccm_bss))
        LONG(ADDR(.bss)) LONG(ADDR(.bss) + SIZEOF(.bss))
        __zero_table_end = .;
        /* One address in each SRAM block, read once before anything is written to any of
         * them (startup.c; ES0430, the SRAM write-error workaround): SRAM1, SRAM2, CCM SRAM. */
        __sram_touch_start = .;
        LONG(0x20000000) LONG(0x20014000) LONG(0x10000000)
        __sram_touch_end = .;
    } > FLASH

    .ARM.exidx : { *(.ARM.exidx* .gnu.linkonce.armexidx.*) } > FLASH

    /* The interrupt's data: the observer state and the published outputs (the PWM task's
     * and the core's static data), and whatever the board marks .ccm_bss. The other tasks'
     * and the packing's data stay in SRAM, as .text above. */
    .ccm_data : ALIGN(4)
    {
        EXCLUDE_FILE(*/obj/firmware/task/*.o */obj/firmware/comm/*.o) */obj/firmware/*.o(.data .data.*)
        */obj/firmware/task/pwm_task.o(.data .data.*)
        . = ALIGN(4);
    } > CCM_DATA AT > FLASH

    .ccm_bss (NOLOAD) : ALIGN(4)
    {
        EXCLUDE_FILE(*/obj/firmware/task/*.o */obj/firmware/comm/*.o) */obj/firmware/*.o(.bss .bss.* COMMON)
        */obj/firmware/task/pwm_task.o(.bss .bss.* COMMON)
        *(.ccm_bss .ccm_bss.*)
        . = ALIGN(4);
    } > CCM_DATA

    /* Its lowest 32 bytes are the MPU's guard region (board/common/fault.h): an overflow faults
     * there instead of writing into the observer's state below. 32-byte aligned. */
    .stack (NOLOAD) : ALIGN(32)
    {
        __stack_guard = .;
        . += STACK_SIZE;
        __stack_top = .;
    } > CCM_DATA

    .data : ALIGN(4)
    {
        *(.data .data.*)
        . = ALIGN(4);
    } > SRAM AT > FLASH

    .bss (NOLOAD) : ALIGN(4)
    {
        *(.bss .bss.* COMMON)
        . = ALIGN(4);
    } > SRAM

    /* The fault record (board/common/fault.c): in no copy or zero table, so that a reset other
     * than power-on finds it as the fault handler left it. */
    .noinit (NOLOAD) : ALIGN(4)
    {
        *(.noinit .noinit.*)
    } > SRAM

    /DISCARD/ : { *(.heap .heap.*) }
}
ASSERT(SIZEOF(.isr_vector) > 0, "no vector table")
