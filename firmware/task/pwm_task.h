/* The PWM-period work, the same on every board and on the host: read the converters, run one
 * observer step, the fault diagnosis and the estimators' hand-off with the accepted
 * calibration, then call the hook. The task owns the state of both rates: the calibration
 * check, the block counter and phase and the block slots (the convention: bg_task.h), the
 * observer's and the diagnosis' state. A board's main() does
 *     hal_init(&obs_calib); pwm_task_init(&obs_calib); bg_task_init();
 *     hal_pwm_task_register(pwm_task_run);
 * and its hook publishes pwm_task_output() into a tear-free snapshot (firmware/snapshot.h),
 * which the background loop reads. The background loop also calls bg_task_poll(). */
#ifndef PWM_TASK_H
#define PWM_TASK_H

#include "bg_task.h"
#include "diag.h"
#include "observer.h"

/* Check the calibration (calib_check, once) and start every module with it if accepted, else
 * with NULL; reset the block counter and the slots. Call before registering the task. */
void pwm_task_init(const obs_calib_t *calib);

/* The hal_task_fn: one PWM period. */
void pwm_task_run(void);

/* Blocks of BG_TASK_DECIM periods closed since pwm_task_init() (wraps; bg_task.h). The block
 * closes after the hook of its last period. */
uint32_t pwm_task_blocks(void);

/* What the background reads (bg_task.c): the accepted calibration (NULL: refused), the block
 * slots by parity and the diagnosis' state, whose background half it runs. */
const obs_calib_t *pwm_task_calib(void);
extern task_slot_t pwm_task_slot[2];

/* Run with calibration c from the next block on: the PWM task takes it at the close of the
 * current block, and every module (observer, diagnosis, estimators) continues from its state
 * with it; pwm_task_calib() says when. c must stay valid while in use. Refused (-1, nothing
 * changes) if c is not accepted (calib_accept), if the task runs with none (its own was
 * refused), if c turns the estimators on or off ([estimator] enable: their state would have to
 * start or stop) or if another one is still pending; else 0.
 * Background context. */
int pwm_task_calib_next(const obs_calib_t *c);
/* The run-time check's (firmware/task/calib_scan.h, from bg_task.c), background context:
 * fail: stop using the running calibration from the next block on, as if init had refused it
 * with the OBS_ST_CALIB_* bits st (outputs zeros, OBS_ST_CALIB_INVALID, st, OBS_ST_INVALID);
 * -1 if none runs or st is 0. A pending pwm_task_calib_next() is dropped.
 * fallback: after a refusal, go back to the calibration init accepted (pwm_task_calib_home(),
 * a board's flash page), not checked again (the caller has just checked its CRC, and init its
 * ranges), with OBS_ST_CALIB_FALLBACK in the status from then on until another calibration
 * is swapped in; -1 if a calibration runs, init refused its own or one is pending.
 * refusals: how many fails took effect. */
int pwm_task_calib_fail(uint32_t st);
int pwm_task_calib_fallback(void);
const obs_calib_t *pwm_task_calib_home(void);
uint32_t pwm_task_calib_refusals(void);
/* 1 while a pwm_task_calib_next() calibration waits for its block, else 0. */
uint32_t pwm_task_calib_pending(void);
/* The first block run with pwm_task_calib() (0 until a swap), and the swaps so far. */
uint32_t pwm_task_calib_block(void);
uint32_t pwm_task_calib_swaps(void);
extern diag_state_t pwm_task_diag;

/* This period's output. Read it only from the task's own context (the hook): the next period
 * overwrites it. The background loop reads the snapshot the hook publishes. Inline, so that
 * the hook has its address as a constant rather than by a call (pwm_task_out is the task's:
 * nothing else writes it). */
extern obs_output_t pwm_task_out;
static inline const obs_output_t *pwm_task_output(void)
{
    return &pwm_task_out;
}

/* Called at the end of each period, from the task's context (NULL = none). The host replay
 * writes its CSV rows from it; a board publishes its snapshot from it. */
typedef void (*pwm_task_hook_fn)(void);
void pwm_task_set_hook(pwm_task_hook_fn hook);

#endif
