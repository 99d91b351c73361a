/* The estimators' place in the two-rate design (firmware/estimator.h): their part of a block
 * slot (the block convention: firmware/task/bg_task.h), the interrupt's side (est_task_sample,
 * every PWM period, after the observer step; est_task_close at a block's last sample) and the
 * background's (est_task_run, once per closed block). During block j the interrupt adds into
 * the slot's acc and publishes its res (the results of block j - 2); the run for block k reads
 * its slot's acc and writes its res. */
#ifndef EST_TASK_H
#define EST_TASK_H

#include "estimator.h"

/* The estimators' part of a block slot: the results and the accumulator, side by side. The
 * part is 8-byte aligned (bg_task.h's slot) and est_task_sample tells gcc so: from a pointer of
 * 4-byte alignment it copies the results in a loop, from an 8-byte aligned one as an unrolled
 * LDM/STM run. */
typedef struct {
    est_result_t res;
    est_acc_t acc;
} est_task_slot_t;
#define EST_TASK_SLOT_ALIGN 8

/* estimator_init with the accepted calibration or NULL (calib.h). Returns whether the
 * results replace the observer's (calibration accepted, [estimator] enable = 1). */
uint32_t est_task_init(const obs_calib_t *calib);

/* The estimators' state, for reading only (an XCP master measures its inner values). */
const est_state_t *est_task_state(void);

/* A slot's part at its reset values (at init, with the block counter). */
void est_task_slot_reset(const obs_calib_t *calib, est_task_slot_t *slot);

/* The background's run for a closed block (from bg_task_run), on its slot's part. */
void est_task_run(const obs_calib_t *calib, est_task_slot_t *slot);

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
                         sizeof r->mass_q31 + sizeof r->grade_q31 + sizeof r->fbrake_q31 +
                         sizeof r->flux_q31 + sizeof r->magnet_q31);
    }
}

/* The interrupt's part for a sample of the current block (its slot's part; enabled: as
 * est_task_init returned): accumulate, then publish into *o. */
static inline void est_task_sample(est_task_slot_t *cur, uint32_t enabled, obs_output_t *o)
{
    est_task_slot_t *slot = __builtin_assume_aligned(cur, EST_TASK_SLOT_ALIGN);
    est_accumulate(&slot->acc, o);
    est_task_publish(&slot->res, enabled, o);
}

/* The interrupt's part at the last sample of a block (after est_task_sample): the rotor
 * speed, the brake-light switch (HAL_BRAKE_*) and the rotor angle (counts) it closes with. */
static inline void est_task_close(est_task_slot_t *cur, uint32_t brake, uint32_t theta_cnt,
                                  const obs_output_t *o)
{
    est_close(&cur->acc, o, brake, theta_cnt);
}

/* The flux estimator's sample of a block: its phase (0 .. BG_TASK_DECIM - 2, not the close), and
 * where hal_voltages_read writes it. Not the block's last sample: that one is the interrupt's
 * longest (the close, the XCP slave's latch: 405 instructions with the voltages there against
 * 400, make bench-target); phase 5 is one of the plain ones (342 at most before). */
#define EST_TASK_VOLT_PHASE 5u
static inline obs_sample_t *est_task_volt_sample(est_task_slot_t *cur)
{
    return &cur->acc.vs;
}

/* The interrupt's part at that sample, after hal_voltages_read: its angle, speed, currents. */
static inline void est_task_volt(est_task_slot_t *cur, uint32_t theta_cnt, const obs_output_t *o)
{
    est_volt(&cur->acc, o, theta_cnt);
}

#endif
