/* The fault diagnosis alone on the host (tests, fault injection, fuzzing): its state with the
 * two block slots' diagnosis parts and the block counter and phase that the PWM task keeps on
 * a board (firmware/task/bg_task.h), the background's run right after each block's last
 * sample, as the host stub runs it. */
#ifndef DIAGRUN_H
#define DIAGRUN_H

#include "diag.h"

typedef struct {
    diag_state_t d;
    diag_blk_t blk[2];   /* by block parity */
    diag_pos_t pos;      /* &blk[blocks & 1], samples into the block */
    uint32_t blocks;     /* blocks closed */
} diagrun_t;

/* calib_accept, then diag_init with what it says. */
void diagrun_init(diagrun_t *r, const obs_calib_t *c);

/* One sample: diag_step, and at the block's last sample diag_bg_run for that block (bg = 0:
 * the interrupt's half alone, the background never runs). */
void diagrun_step(diagrun_t *r, const obs_calib_t *c, const obs_sample_t *in,
                  obs_output_t *out, int bg);

#endif
