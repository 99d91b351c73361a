/* The run-time check of the running calibration: its CRC-32 again, a slice of bytes per
 * background block, so that a bit that flips after calib_check accepted it at init (a RAM
 * working page hit by a particle, a flash cell that gave way, a stray write) is found within
 * one pass, however long the check of the whole image would take in one block. The background
 * task runs it (bg_task.c) on pwm_task_calib() and acts on a mismatch (pwm_task.h,
 * pwm_task_calib_fail). docs/faults.md, "The calibration at run time", has the latency. */
#ifndef CALIB_SCAN_H
#define CALIB_SCAN_H

#include <stdint.h>
#include "calib.h"

/* Bytes per block: 16 bytes of a bitwise CRC cost about 800 instructions (make bench-target's
 * bg_task_run), and a 600 B calibration takes 38 blocks a pass (38 ms at 1 kHz). */
#define CALIB_SCAN_SLICE 16u

typedef struct {
    const obs_calib_t *calib;   /* the calibration under check (NULL: none) */
    uint32_t at;                /* its bytes checked in this pass */
    uint32_t reg;               /* crc32_update's register over them */
    uint32_t passes;            /* whole passes that matched */
} calib_scan_t;

/* What a step found. */
#define CALIB_SCAN_BUSY 0u   /* the pass goes on */
#define CALIB_SCAN_OK   1u   /* a pass ended: the bytes match the calibration's crc32 */
#define CALIB_SCAN_BAD  2u   /* a pass ended: they do not */

/* Start a pass over c (NULL: every step is BUSY and does nothing). */
void calib_scan_start(calib_scan_t *s, const obs_calib_t *c);

/* The next `slice` bytes (the last slice of a pass may be shorter); at the end of a pass the
 * verdict, and the next pass starts. */
uint32_t calib_scan_step(calib_scan_t *s, uint32_t slice);

#endif
