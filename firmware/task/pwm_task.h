/* The PWM-period work, the same on every board and on the host: read the converters, run one
 * observer step and the fault diagnosis with the const calibration, then call the hook. A
 * board's main() does
 *     hal_init(&obs_calib); pwm_task_init(&obs_calib); hal_pwm_task_register(pwm_task_run);
 * and its hook publishes pwm_task_output() into a tear-free snapshot (firmware/snapshot.h),
 * which the background loop reads. The background loop also calls bg_task_poll() (bg_task.h),
 * which pwm_task_init() resets. */
#ifndef PWM_TASK_H
#define PWM_TASK_H

#include "observer.h"

/* observer_init() on the task's own state; call before registering the task. */
void pwm_task_init(const obs_calib_t *calib);

/* The hal_task_fn: one PWM period. */
void pwm_task_run(void);

/* Blocks of BG_TASK_DECIM periods closed since pwm_task_init() (wraps; bg_task.h). The block
 * closes after the hook of its last period. */
uint32_t pwm_task_blocks(void);

/* The background work of the task's own modules (the diagnosis' turn evaluations) for block
 * k; bg_task_run() calls it. */
void pwm_task_bg_run(uint32_t k);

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
