/* The block convention of the background task (hal/bg_task.h): one run per closed block, in
 * order, and an overrun for every run that starts after its block's results are due. */
#include "check.h"
#include "bg_task.h"
#include "calibgen.h"
#include "params.h"
#include "pwm_task.h"

static void periods(uint32_t n)
{
    uint32_t i;
    for (i = 0u; i < n; i++) {
        pwm_task_run();
    }
}

TEST(bg_task_blocks)
{
    static obs_calib_t calib;
    params_t p;
    obs_scales_t fs;
    char err[256];
    params_defaults(&p);
    CHECK_EQ_INT(calibgen_build(&p, &calib, &fs, err, sizeof err), 0);
    pwm_task_init(&calib);

    /* 19 periods: block 0 is still open, nothing to run */
    periods(BG_TASK_DECIM - 1u);
    CHECK_EQ_INT(pwm_task_blocks(), 0);
    CHECK_EQ_INT(bg_task_poll(), 0);
    /* its 20th period closes it; a poll in block 1 is in time */
    periods(1u);
    CHECK_EQ_INT(pwm_task_blocks(), 1);
    CHECK_EQ_INT(bg_task_poll(), 1);
    CHECK_EQ_INT(bg_task_done(), 1);
    CHECK_EQ_INT(bg_task_overruns(), 0);
    CHECK_EQ_INT(bg_task_poll(), 0);
    /* three more blocks before the next poll: blocks 1 and 2 run late (block 3's and 4's
     * interrupts already read their results), block 3 in time */
    periods(3u * BG_TASK_DECIM);
    CHECK_EQ_INT(pwm_task_blocks(), 4);
    CHECK_EQ_INT(bg_task_poll(), 3);
    CHECK_EQ_INT(bg_task_done(), 4);
    CHECK_EQ_INT(bg_task_overruns(), 2);
    /* init forgets every block */
    pwm_task_init(&calib);
    CHECK_EQ_INT(pwm_task_blocks(), 0);
    CHECK_EQ_INT(bg_task_done(), 0);
    CHECK_EQ_INT(bg_task_overruns(), 0);
}
