/* The background task: the slow half of the two-rate design. The PWM task (pwm_task.h) closes
 * a block every BG_TASK_DECIM PWM periods; bg_task_poll(), called from every board's main loop
 * (and by the host stub after every sample), runs the background work once per closed block,
 * in order. The work in it (fault evaluations, estimators, CAN scheduling) is too slow for the
 * interrupt and needs no more than the block rate (1 kHz at 20 kHz).
 *
 * The block convention, which keeps the host replay and a board bit-identical whatever the
 * background's actual timing:
 * - block k is PWM samples [k N, (k + 1) N), N = BG_TASK_DECIM; after its last sample
 *   pwm_task_blocks() reads k + 1;
 * - a module's interrupt-side accumulator is double-buffered by block parity: during block j
 *   the interrupt adds into acc[j & 1]; the background's run for block k reads acc[k & 1] and
 *   zeroes it. It runs during block k + 1, and must end before block k + 2 starts;
 * - its results for block k go to res[k & 1]; the interrupt in block j reads res[j & 1], the
 *   results of block j - 2: a fixed latency of two blocks (2 ms at the defaults).
 * A run that starts after block k + 2 has begun is an overrun: the results of that block may
 * already be in use, so bg_task_overruns() counts it (a board must show 0). */
#ifndef BG_TASK_H
#define BG_TASK_H

#include <stdint.h>
#include "observer.h"

#define BG_TASK_DECIM 20u   /* PWM periods per block */

/* Forget every block; called by pwm_task_init(). */
void bg_task_init(const obs_calib_t *calib);

/* Run the background work for every block closed since the last call. Returns the number of
 * blocks run (0: nothing was due, the loop may sleep). Main-loop context only. */
uint32_t bg_task_poll(void);

/* The background work of block k, in order; bg_task_poll() calls it once per closed block. */
void bg_task_run(uint32_t k);

/* Blocks run so far, and runs that started too late (see above). */
uint32_t bg_task_done(void);
uint32_t bg_task_overruns(void);

#endif
