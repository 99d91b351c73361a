/* The PWM-period work shared by every board and the host (see pwm_task.h). */
#include "pwm_task.h"

#include <stddef.h>
#include "bg_task.h"
#include "diag.h"
#include "est_task.h"
#include "hal.h"

static obs_state_t state;
static diag_state_t diag;   /* fault diagnosis, run right after each observer step */
static const obs_calib_t *calib;
static pwm_task_hook_fn hook;
/* This period's estimates (pwm_task.h). Static storage, like the sample below, to keep them
 * off the interrupt stack (its budget is 128 B, board/README.md). */
obs_output_t pwm_task_out;
/* Samples into the current block, and blocks closed (bg_task.h). */
static uint32_t block_phase;
static volatile uint32_t blocks;

/* The diagnosis hands its sector sums over by blocks of its own sample count, which starts
 * with this task's (both reset in pwm_task_init): the same blocks. */
typedef char diag_block_is_bg_block[(DIAG_BLOCK == BG_TASK_DECIM) ? 1 : -1];

void pwm_task_init(const obs_calib_t *c)
{
    calib = c;
    observer_init(&state, c);
    diag_init(&diag, c);
    block_phase = 0u;
    blocks = 0u;
    est_task_init(c);
    bg_task_init(c);
}

void pwm_task_run(void)
{
    static obs_sample_t in;
    hal_currents_read(&in);
    in.theta_cnt = hal_angle_read();
    observer_step(&state, calib, &in, &pwm_task_out);
    diag_step(&diag, calib, &in, &pwm_task_out);
    est_task_sample(&pwm_task_out);
    if (hook != NULL) {
        hook();
    }
    if (++block_phase == BG_TASK_DECIM) {
        est_task_close(blocks, hal_brake_read(), in.theta_cnt, &pwm_task_out);
        block_phase = 0u;
        blocks++;
    }
}

uint32_t pwm_task_blocks(void)
{
    return blocks;
}

void pwm_task_bg_run(uint32_t k)
{
    (void)k;   /* the diagnosis counts its own blocks (the same ones) */
    diag_bg_run(&diag);
}

void pwm_task_set_hook(pwm_task_hook_fn h)
{
    hook = h;
}
