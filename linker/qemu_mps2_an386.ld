/* QEMU mps2-an386 (Arm MPS2 FPGA image AN386, Cortex-M4F). Memory map from Arm AN386
 * (DAI 0386) as qemu models it (hw/arm/mps2.c): ZBT SSRAM1, 4 MB at 0x00000000, holds the
 * image and the vector table (the boot memory; it stands in for flash); ZBT SSRAM2/3, 4 MB at
 * 0x20000000, is the data RAM. No heap: nothing may define or use one (no .heap section, and
 * no libc that would want sbrk). */
MEMORY
{
    FLASH (rx) : ORIGIN = 0x00000000, LENGTH = 4M
    RAM   (rw) : ORIGIN = 0x20000000, LENGTH = 4M
}

/* Main stack, explicit: start-up, the background loop and every interrupt on top of it. */
STACK_SIZE = 4K;

ENTRY(Reset_Handler)

SECTIONS
{
    .isr_vector : ALIGN(4)
    {
        KEEP(*(.isr_vector))
    } > FLASH

    .text : ALIGN(4)
    {
        *(.text .text.*)
    } > FLASH

    .rodata : ALIGN(4)
    {
        *(.rodata .rodata.*)
        /* For board/common/startup.c: what to copy ({load, start, end}) and zero. */
        . = ALIGN(4);
        __copy_table_start = .;
        LONG(LOADADDR(.data)) LONG(ADDR(.data)) LONG(ADDR(.data) + SIZEOF(.data))
        __copy_table_end = .;
        __zero_table_start = .;
        LONG(ADDR(.bss)) LONG(ADDR(.bss) + SIZEOF(.bss))
        __zero_table_end = .;
        __sram_touch_start = .;   /* none: the SRAM erratum is the G474's */
        __sram_touch_end = .;
    } > FLASH

    .ARM.exidx : { *(.ARM.exidx* .gnu.linkonce.armexidx.*) } > FLASH

    .data : ALIGN(4)
    {
        *(.data .data.*)
        . = ALIGN(4);
    } > RAM AT > FLASH

    .bss (NOLOAD) : ALIGN(4)
    {
        *(.bss .bss.* COMMON)
        . = ALIGN(4);
    } > RAM

    /* Its lowest 32 bytes are the MPU's guard region (board/common/fault.h): 32-byte aligned. */
    .stack (NOLOAD) : ALIGN(32)
    {
        __stack_guard = .;
        . += STACK_SIZE;
        __stack_top = .;
    } > RAM

    /* The fault record (board/common/fault.c): in no copy or zero table, and above the stack,
     * where an overflow does not reach. NOLOAD, so no loadable segment holds it: qemu's
     * system reset reloads those (and zeroes their .bss part), not this. */
    .noinit (NOLOAD) : ALIGN(4)
    {
        *(.noinit .noinit.*)
    } > RAM

    /DISCARD/ : { *(.heap .heap.*) }
}
ASSERT(SIZEOF(.isr_vector) > 0, "no vector table")
