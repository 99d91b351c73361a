/* The block convention of the background task (firmware/task/bg_task.h): one run per closed block, in
 * order, and an overrun for every run that starts after its block's results are due. */
#include "check.h"
#include "bg_task.h"
#include <stddef.h>
#include <string.h>
#include "calibgen.h"
#include "crc32.h"
#include "est_task.h"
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
    bg_task_init();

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
    /* init forgets every block (the PWM task's counter, the background's cursor) */
    pwm_task_init(&calib);
    bg_task_init();
    CHECK_EQ_INT(pwm_task_blocks(), 0);
    CHECK_EQ_INT(bg_task_done(), 0);
    CHECK_EQ_INT(bg_task_overruns(), 0);
}

/* The PWM task's publish (est_task_publish, block copies) against the field-by-field rule of
 * est_publish: enabled, Fx..vx and the estimator's status bits from the result and the other
 * status bits kept; either way mass, grade, brake force from the result; nothing else moves. */
TEST(bg_task_publish_fields)
{
    uint32_t enable;
    for (enable = 0u; enable < 2u; enable++) {
        /* static: no pattern left on the stack for a later test's uninitialised output (the
         * observer leaves mass, grade, brake, and test_observer.c compares whole outputs) */
        static est_result_t r;
        static obs_output_t o, ref;
        uint32_t i;
        int32_t *w = (int32_t *)(void *)&o;
        r.fx_q31 = 101; r.fzf_q31 = -102; r.fzr_q31 = 103; r.ax_q31 = -104; r.vx_q31 = 105;
        r.status = OBS_ST_STANDSTILL | OBS_ST_BRAKING;
        r.mass_q31 = 106; r.grade_q31 = -107; r.fbrake_q31 = 108;
        for (i = 0u; i < (sizeof o / sizeof(int32_t)); i++) {
            w[i] = (int32_t)(0x5a5a0000u + i);
        }
        o.status = 0xffffffffu & ~OBS_ST_BRAKING;
        ref = o;
        est_publish(&r, enable, &ref);
        est_task_publish(&r, enable, &o);
        CHECK(memcmp(&o, &ref, sizeof o) == 0);
        CHECK_EQ_INT(o.mass_q31, 106);
        CHECK_EQ_INT(o.grade_q31, -107);
        CHECK_EQ_INT(o.fbrake_q31, 108);
        CHECK_EQ_INT(o.tm_q31, (int32_t)(0x5a5a0000u + 1u));
        if (enable != 0u) {
            CHECK_EQ_INT(o.fx_q31, 101);
            CHECK_EQ_INT(o.vx_q31, 105);
            CHECK_EQ_INT(o.status, (0xffffffffu & ~EST_ST_MASK) | OBS_ST_STANDSTILL |
                                   OBS_ST_BRAKING);
        } else {
            CHECK_EQ_INT(o.fx_q31, (int32_t)(0x5a5a0000u + (offsetof(obs_output_t, fx_q31) / 4u)));
            CHECK_EQ_INT(o.status, 0xffffffffu & ~OBS_ST_BRAKING);
        }
    }
}

/* The calibration swap (pwm_task_calib_next): refused when not accepted or while one is
 * pending, taken at the block's close, not before. */
TEST(bg_task_calib_swap)
{
    static obs_calib_t calib, next, bad;
    params_t p;
    obs_scales_t fs;
    char err[256];
    params_defaults(&p);
    CHECK_EQ_INT(calibgen_build(&p, &calib, &fs, err, sizeof err), 0);
    p.observer_speed_bandwidth_hz = 40.0;
    CHECK_EQ_INT(calibgen_build(&p, &next, &fs, err, sizeof err), 0);
    bad = next;
    bad.pll_kp++;   /* the CRC no longer matches */
    pwm_task_init(&calib);
    bg_task_init();
    periods(5u);
    CHECK_EQ_INT(pwm_task_calib_next(&bad), -1);
    CHECK_EQ_INT(pwm_task_calib_pending(), 0);
    bad = next;
    bad.est.enable = 1u - bad.est.enable;   /* the estimators' switch is not swapped */
    bad.crc32 = crc32_ieee(&bad, (uint32_t)offsetof(obs_calib_t, crc32));
    CHECK_EQ_INT(pwm_task_calib_next(&bad), -1);
    CHECK_EQ_INT(pwm_task_calib_next(&next), 0);
    CHECK_EQ_INT(pwm_task_calib_pending(), 1);
    CHECK_EQ_INT(pwm_task_calib_next(&calib), -1);   /* one at a time */
    periods(BG_TASK_DECIM - 6u);                      /* the block's 19th sample */
    CHECK(pwm_task_calib() == &calib);
    periods(1u);                                      /* its close */
    CHECK(pwm_task_calib() == &next);
    CHECK_EQ_INT(pwm_task_calib_pending(), 0);
    CHECK_EQ_INT(pwm_task_blocks(), 1);
}
