/* The PWM-period work, the same on every board and on the host: read the converters, run one
 * observer step with the const calibration, publish the result. A board's main() does
 *     hal_init(&obs_calib); pwm_task_init(&obs_calib); hal_pwm_task_register(pwm_task_run);
 * and the background loop reads pwm_task_output(). */
#ifndef PWM_TASK_H
#define PWM_TASK_H

#include "observer.h"

/* observer_init() on the task's own state; call before registering the task. */
void pwm_task_init(const obs_calib_t *calib);

/* The hal_task_fn: one PWM period. */
void pwm_task_run(void);

/* The last published output. A plain copy for now: read it from the task's own context (the
 * host hook) until a tear-free snapshot replaces pwm_task.c's publish(). */
const obs_output_t *pwm_task_output(void);

/* Called right after each publish, from the task's context (NULL = none). The host replay
 * writes its CSV rows from it; a board leaves it NULL. */
typedef void (*pwm_task_hook_fn)(void);
void pwm_task_set_hook(pwm_task_hook_fn hook);

#endif
