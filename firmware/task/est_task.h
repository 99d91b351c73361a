/* The estimators' place in the two-rate design (firmware/estimator.h, firmware/task/bg_task.h): the
 * double-buffered hand-off by block parity, the interrupt's side (est_task_sample, every PWM
 * period, after the observer step; est_task_close at a block's last sample) and the
 * background's (est_task_run, once per closed block). During block j the interrupt adds into
 * est_task_slot[j & 1].acc and publishes est_task_slot[j & 1].res (the results of block j - 2);
 * the run for block k reads est_task_slot[k & 1].acc and writes est_task_slot[k & 1].res. */
#ifndef EST_TASK_H
#define EST_TASK_H

#include "estimator.h"

/* One parity's results and accumulator, side by side. The slots are 8-byte aligned (est_task.c)
 * and est_task_sample tells gcc so: from a pointer of 4-byte alignment it copies the results in
 * a loop, from an 8-byte aligned one as an unrolled LDM/STM run. */
typedef struct {
    est_result_t res;
    est_acc_t acc;
} est_task_slot_t;
#define EST_TASK_SLOT_ALIGN 8
extern est_task_slot_t est_task_slot[2];

/* The interrupt's side in one place, so that a sample's hand-off costs one base address and one
 * LDRD: the slot of the current block (est_task_close moves it on, est_task_init resets it to
 * block 0's) and whether the results replace the observer's (est_task_init: the calibration
 * was accepted and has [estimator] enable = 1). */
typedef struct {
    est_task_slot_t *cur;
    uint32_t enabled;
} est_task_isr_t;
extern est_task_isr_t est_task_isr;

/* estimator_init and both results at their reset values; called by pwm_task_init(). */
void est_task_init(const obs_calib_t *calib);

/* The background's run for block k (from bg_task_run). */
void est_task_run(const obs_calib_t *calib, uint32_t k);

/* est_publish (estimator.h) in block copies: est_result_t is laid out as obs_output_t from
 * fx_q31 to fbrake_q31 (firmware/task/est_task.c checks it), so the results go over as runs of words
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

/* The interrupt's part for a sample of the current block: accumulate, then publish into *o. */
static inline void est_task_sample(obs_output_t *o)
{
    const est_task_isr_t isr = est_task_isr;
    est_task_slot_t *slot = __builtin_assume_aligned(isr.cur, EST_TASK_SLOT_ALIGN);
    est_accumulate(&slot->acc, o);
    est_task_publish(&slot->res, isr.enabled, o);
}

/* The interrupt's part at the last sample of block `block` (after est_task_sample): the rotor
 * speed, the brake-light switch (HAL_BRAKE_*) and the rotor angle (counts) it closes with; the
 * next block's slot. */
static inline void est_task_close(uint32_t block, uint32_t brake, uint32_t theta_cnt,
                                  const obs_output_t *o)
{
    est_close(&est_task_isr.cur->acc, o, brake, theta_cnt);
    est_task_isr.cur = &est_task_slot[(block + 1u) & 1u];
}

#endif
