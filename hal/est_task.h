/* The estimators' place in the two-rate design (firmware/estimator.h, hal/bg_task.h): the
 * double-buffered hand-off by block parity, the interrupt's side (est_task_sample, every PWM
 * period, after the observer step) and the background's (est_task_run, once per closed block).
 * During block j the interrupt adds into est_task_acc[j & 1] and publishes est_task_res[j & 1]
 * (the results of block j - 2); the run for block k reads est_task_acc[k & 1] and writes
 * est_task_res[k & 1]. */
#ifndef EST_TASK_H
#define EST_TASK_H

#include "estimator.h"

extern est_acc_t est_task_acc[2];
extern est_result_t est_task_res[2];
/* 1 when the calibration was accepted and has [estimator] enable = 1 (est_task_init). */
extern uint32_t est_task_enabled;

/* estimator_init and both results at their reset values; called by pwm_task_init(). */
void est_task_init(const obs_calib_t *calib);

/* The background's run for block k (from bg_task_run). */
void est_task_run(const obs_calib_t *calib, uint32_t k);

/* est_publish (estimator.h) in block copies: est_result_t is laid out as obs_output_t from
 * fx_q31 to fbrake_q31 (hal/est_task.c checks it), so the results go over as runs of words
 * (ldm/stm; __builtin_memcpy, since -ffreestanding makes memcpy a call) and only the status
 * is merged field by field. The same values as est_publish (tests/test_bg_task.c checks it). */
static inline void est_task_publish(const est_result_t *r, uint32_t enable, obs_output_t *o)
{
    if (enable != 0u) {
        const uint32_t st = o->status;
        __builtin_memcpy(&o->fx_q31, r, sizeof *r);
        o->status = (st & ~EST_ST_MASK) | r->status;
    } else {
        __builtin_memcpy(&o->mass_q31, &r->mass_q31,
                         sizeof r->mass_q31 + sizeof r->grade_q31 + sizeof r->fbrake_q31);
    }
}

/* The interrupt's part for a sample of block `block`: accumulate, then publish into *o. */
static inline void est_task_sample(uint32_t block, obs_output_t *o)
{
    uint32_t j = block & 1u;
    est_accumulate(&est_task_acc[j], o);
    est_task_publish(&est_task_res[j], est_task_enabled, o);
}

/* The interrupt's part at the last sample of block `block` (after est_task_sample): the rotor
 * speed and the brake-light switch (HAL_BRAKE_*) it closes with. */
static inline void est_task_close(uint32_t block, uint32_t brake, const obs_output_t *o)
{
    est_close(&est_task_acc[block & 1u], o, brake);
}

#endif
