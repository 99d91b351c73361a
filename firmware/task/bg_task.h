/* The background task: the slow half of the two-rate design. The PWM task (pwm_task.h) closes
 * a block every BG_TASK_DECIM PWM periods; bg_task_poll(), called from every board's main loop
 * (and by the host stub after every sample), runs the background work once per closed block,
 * in order. The work in it (fault evaluations, estimators, CAN scheduling) is too slow for the
 * interrupt and needs no more than the block rate (1 kHz at 20 kHz).
 *
 * The block convention, the one hand-off between the two rates of every module (the
 * diagnosis', the estimators'), which keeps the host replay and a board bit-identical whatever
 * the background's actual timing:
 * - block k is PWM samples [k N, (k + 1) N), N = BG_TASK_DECIM, counted by the PWM task alone:
 *   its sample-in-block phase and its block counter (after block k's last sample
 *   pwm_task_blocks() reads k + 1); the background's only counter is its cursor, the blocks
 *   it has run (bg_task_done());
 * - every module's interrupt-to-background data and background-to-interrupt results lie in
 *   one double buffer by block parity, the PWM task's slots (task_slot_t below): during block j
 *   the interrupt writes its data into slot j & 1 (the diagnosis' sample log and marks, the
 *   estimators' sums); the background's run for block k reads slot k & 1's and clears what it
 *   sums. It runs during block k + 1, and must end before block k + 2 starts;
 * - its results for block k go to the same slot (the diagnosis' latched bits, the estimators'
 *   est_result_t); the interrupt in block j reads slot j & 1's, the results of block j - 2: a
 *   fixed latency of two blocks (2 ms at the defaults).
 * A run that starts after block k + 2 has begun is an overrun: the results of that block may
 * already be in use, so bg_task_overruns() counts it (a board must show 0).
 *
 * The dependency goes one way: the background reads what the PWM task publishes (its block
 * counter, slots, accepted calibration and diagnosis state, pwm_task.h); the PWM task uses
 * only the types and constants of this header, never the background's functions or state. */
#ifndef BG_TASK_H
#define BG_TASK_H

#include <stdint.h>
#include "diag.h"
#include "est_task.h"

#define BG_TASK_DECIM 20u   /* PWM periods per block */

/* One block's slot: each module's part of the hand-off. The estimators' part first, so that it
 * keeps the slot's 8-byte alignment (est_task.h), and the size a multiple of 8 (checked in
 * firmware/task/pwm_task.c), so that it keeps it in the second slot too. */
typedef struct {
    est_task_slot_t est;
    diag_blk_t diag;
} task_slot_t;
#define TASK_SLOT_ALIGN EST_TASK_SLOT_ALIGN

/* Forget every block run; call after pwm_task_init(), which starts the block counter again. */
void bg_task_init(void);

/* Run the background work for every block closed since the last call. Returns the number of
 * blocks run (0: nothing was due, the loop may sleep). Main-loop context only. */
uint32_t bg_task_poll(void);

/* The background work of block k, in order; bg_task_poll() calls it once per closed block. */
void bg_task_run(uint32_t k);

/* Whole passes of the run-time calibration check that matched, since it last started on the
 * running calibration (firmware/task/calib_scan.h). */
uint32_t bg_task_calib_passes(void);

/* Blocks run so far, and runs that started too late (see above). */
uint32_t bg_task_done(void);
uint32_t bg_task_overruns(void);

#endif
