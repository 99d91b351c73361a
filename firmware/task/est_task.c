/* The estimators' hand-off and background run (see est_task.h). */
#include "est_task.h"

#include <stddef.h>

/* est_task_publish copies est_result_t as a run of words into obs_output_t from fx_q31 on:
 * the same fields in the same places. */
#define SAME_AT(f) (offsetof(est_result_t, f) == (offsetof(obs_output_t, f) - \
                                                 offsetof(obs_output_t, fx_q31)))
typedef char res_laid_out_as_output[(SAME_AT(fx_q31) && SAME_AT(fzf_q31) && SAME_AT(fzr_q31) &&
                                     SAME_AT(ax_q31) && SAME_AT(vx_q31) && SAME_AT(status) &&
                                     SAME_AT(mass_q31) && SAME_AT(grade_q31) &&
                                     SAME_AT(fbrake_q31) &&
                                     (sizeof(est_result_t) ==
                                      (sizeof(obs_output_t) - offsetof(obs_output_t, fx_q31))))
                                    ? 1 : -1];

__attribute__((aligned(EST_TASK_SLOT_ALIGN))) est_task_slot_t est_task_slot[2];
est_task_isr_t est_task_isr;
static est_state_t est;

void est_task_init(const obs_calib_t *calib)
{
    uint32_t i;
    estimator_init(&est, calib);
    est_task_isr.cur = &est_task_slot[0];
    est_task_isr.enabled = 0u;
    if ((observer_calib_ok(calib) != 0) && (calib->est.enable != 0u)) {
        est_task_isr.enabled = 1u;
    }
    for (i = 0u; i < 2u; i++) {
        est_task_slot[i].acc.tm = 0;
        est_task_slot[i].acc.wm = 0;
        est_task_slot[i].acc.theta = 0u;
        est_task_slot[i].acc.brake = EST_BRAKE_UNKNOWN;
        estimator_result_reset(calib, &est_task_slot[i].res);
    }
}

void est_task_run(const obs_calib_t *calib, uint32_t k)
{
    uint32_t j = k & 1u;
    estimator_block(&est, calib, &est_task_slot[j].acc, &est_task_slot[j].res);
}
