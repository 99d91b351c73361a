/* The fault handlers every board shares (fault.c): HardFault, MemManage, BusFault, UsageFault
 * (and the NMI, which is the QEMU board's watchdog warning) record what happened in
 * fault_record (firmware/comm/fault_rec.h), kept in the .noinit section that start-up leaves
 * alone (linker/), then end the run the board's way (fault_board_end). The MPU guards the
 * stack's lowest 32 bytes (fault_mpu_guard). board/README.md, "Fault records". */
#ifndef FAULT_H
#define FAULT_H

#include <stdint.h>
#include "fault_rec.h"

extern fault_rec_t fault_record;

/* MemManage, BusFault and UsageFault enabled (else they escalate to HardFault and the record
 * says less), and MPU region 0 over the stack guard: no access, never executed, the default
 * memory map everywhere else. An overflow then faults (MemManage, DACCVIOL) at the guard
 * instead of writing into what lies below the stack. */
void fault_mpu_guard(void);

/* The board's end of a fault, after the record is written: a reset (SYSRESETREQ), or for its
 * watchdog's warning, the wait for the watchdog's reset. */
__attribute__((noreturn)) void fault_board_end(uint32_t cause);

/* The common handler (in assembly: it must not push onto a stack that may have overflowed). */
void Fault_Handler(void);

#endif
