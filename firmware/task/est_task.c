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
                                     SAME_AT(fbrake_q31) && SAME_AT(flux_q31) &&
                                     SAME_AT(magnet_q31) &&
                                     (sizeof(est_result_t) ==
                                      (sizeof(obs_output_t) - offsetof(obs_output_t, fx_q31))))
                                    ? 1 : -1];

static est_state_t est;   /* the background's: only est_task_run touches it after init */

uint32_t est_task_init(const obs_calib_t *calib)
{
    estimator_init(&est, calib);
    return ((calib != NULL) && (calib->est.enable != 0u)) ? 1u : 0u;
}

void est_task_slot_reset(const obs_calib_t *calib, est_task_slot_t *slot)
{
    slot->acc.tm = 0;
    slot->acc.wm = 0;
    slot->acc.theta = 0u;
    slot->acc.brake = EST_BRAKE_UNKNOWN;
    slot->acc.vs.has_v = 0u;
    estimator_result_reset(calib, &slot->res);
}

void est_task_run(const obs_calib_t *calib, est_task_slot_t *slot)
{
    estimator_block(&est, calib, &slot->acc, &slot->res);
}

const est_state_t *est_task_state(void)
{
    return &est;
}
