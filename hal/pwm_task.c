/* The PWM-period work shared by every board and the host (see pwm_task.h). */
#include "pwm_task.h"

#include <stddef.h>
#include "diag.h"
#include "hal.h"

static obs_state_t state;
static diag_state_t diag;   /* fault diagnosis, run right after each observer step */
static const obs_calib_t *calib;
static obs_output_t published;
static pwm_task_hook_fn hook;

/* The one place the output leaves the task: swap this for a tear-free snapshot. */
static void publish(const obs_output_t *out)
{
    published = *out;
}

void pwm_task_init(const obs_calib_t *c)
{
    calib = c;
    observer_init(&state, c);
    diag_init(&diag, c);
}

void pwm_task_run(void)
{
    obs_sample_t in;
    obs_output_t out;
    hal_currents_read(&in);
    in.theta_cnt = hal_angle_read();
    observer_step(&state, calib, &in, &out);
    diag_step(&diag, calib, &in, &out);
    publish(&out);
    if (hook != NULL) {
        hook();
    }
}

const obs_output_t *pwm_task_output(void)
{
    return &published;
}

void pwm_task_set_hook(pwm_task_hook_fn h)
{
    hook = h;
}
