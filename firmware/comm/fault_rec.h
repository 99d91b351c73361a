/* The fault record: what ended the last run (a fault exception, or a watchdog reset), kept in
 * RAM that the start-up code does not clear (a board's .noinit section, linker/) and reported
 * once at the next boot, as one CAN frame (EVO_FaultRecord, can.base_id + FAULT_REC_MSG) and
 * one text line. The record's format, its check and its reports are here, the same on every
 * board; the handlers that fill it and the reset cause are a board's (board/common/fault.c,
 * board/README.md "Fault records"). docs/faults.md, "Faults of the controller itself". */
#ifndef FAULT_REC_H
#define FAULT_REC_H

#include <stdint.h>
#include "can_msg.h"

/* What ended the run (fault_rec_t.cause): the ARMv7-M exception number of the handler that
 * wrote the record (B1.5.2), or 1 (the reset's own number, never a fault's) for a watchdog. */
#define FAULT_CAUSE_NONE       0u
#define FAULT_CAUSE_WATCHDOG   1u   /* the watchdog was not fed: a task stopped progressing */
#define FAULT_CAUSE_HARDFAULT  3u
#define FAULT_CAUSE_MEMMANAGE  4u   /* the MPU: e.g. the stack's guard region (an overflow) */
#define FAULT_CAUSE_BUSFAULT   5u
#define FAULT_CAUSE_USAGEFAULT 6u

/* The reset cause as the board read it at the boot after (fault_rec_t.reset). */
#define FAULT_RESET_UNKNOWN  0u
#define FAULT_RESET_POWER    1u   /* power-on or brown-out: the record is new */
#define FAULT_RESET_PIN      2u   /* the reset pin (a debugger, a button) */
#define FAULT_RESET_SOFTWARE 3u   /* SYSRESETREQ: a fault handler's, after writing the record */
#define FAULT_RESET_WATCHDOG 4u

#define FAULT_REC_MAGIC 0x46524543u   /* "FREC" */

/* fault_rec_t.flags */
#define FAULT_FLAG_NO_FRAME 1u   /* the exception entry could not stack its frame (CFSR MSTKERR or
                                    STKERR: the stack overflowed into its guard): pc, lr, xpsr
                                    are 0, not known */

typedef struct {
    uint32_t magic;     /* FAULT_REC_MAGIC: written by this firmware (else RAM as it powered up) */
    uint32_t count;     /* faults and watchdog resets recorded since the record was new */
    uint32_t cause;     /* FAULT_CAUSE_* */
    uint32_t pc;        /* stacked by the exception entry: the faulting (or stalled) instruction */
    uint32_t lr;        /* stacked: the interrupted code's return address */
    uint32_t xpsr;      /* stacked */
    uint32_t cfsr;      /* SCB CFSR, HFSR, MMFAR, BFAR as the handler found them */
    uint32_t hfsr;
    uint32_t mmfar;
    uint32_t bfar;
    uint32_t flags;     /* FAULT_FLAG_* */
    uint32_t reset;     /* FAULT_RESET_*, written at the boot after */
    uint32_t pending;   /* 1: not reported yet */
    uint32_t crc;       /* crc32_ieee of every word before */
} fault_rec_t;

/* 1 if *r was written by this firmware and is whole (magic and CRC), else 0. */
uint32_t fault_rec_valid(const fault_rec_t *r);

/* A fault handler's: *r becomes what (cause .. flags), counted on from a valid record (else
 * count 1), pending, its CRC made. No stack beyond a few words, no call but crc32_ieee. */
void fault_rec_store(fault_rec_t *r, const fault_rec_t *what);

/* At boot, before anything else uses *r: a record whose magic or CRC is wrong (power-on) is
 * made new and empty; a pending one gets the reset cause. A watchdog reset with nothing
 * pending (a watchdog that resets without a handler, the G474's IWDG) is recorded as
 * FAULT_CAUSE_WATCHDOG. Returns 1 if *r is to be reported (then call fault_rec_reported()). */
uint32_t fault_rec_boot(fault_rec_t *r, uint32_t reset);
void fault_rec_reported(fault_rec_t *r);

/* The CAN message's index (identifier can.base_id + FAULT_REC_MSG: after the cyclic ones, the
 * index 6 being EVO_Magnet's) and its frame: byte 0 the E2E profile 1 CRC-8 as every message
 * (can_msg.h), byte 1 bits 0..3 the cause, bits 4..7 the count (15 = 15 or more), bytes 2..5
 * the PC, bytes 6..7 the fault status (fault_rec_fsr). */
#define FAULT_REC_MSG 7u
void fault_rec_frame(can_frame_t *f, const fault_rec_t *r, const can_calib_t *c);

/* CFSR in 16 bits: its low half (MemManage and BusFault status, bit 14 reserved) when not 0,
 * else the UsageFault status (CFSR bits 16..25) with bit 14 set, 0 if CFSR is 0. */
uint32_t fault_rec_fsr(uint32_t cfsr);

/* The record as one line, "fault_record: cause=4 count=1 pc=0x... lr=0x... xpsr=0x...
 * cfsr=0x... hfsr=0x... mmfar=0x... bfar=0x... flags=0 reset=3\n", into buf (at least
 * FAULT_REC_LINE_MAX bytes); returns its length. */
#define FAULT_REC_LINE_MAX 192u
uint32_t fault_rec_line(char *buf, const fault_rec_t *r);

#endif
