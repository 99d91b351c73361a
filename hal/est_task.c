/* The estimators' hand-off and background run (see est_task.h). */
#include "est_task.h"

est_acc_t est_task_acc[2];
est_result_t est_task_res[2];
uint32_t est_task_enabled;
static est_state_t est;

void est_task_init(const obs_calib_t *calib)
{
    uint32_t i;
    estimator_init(&est, calib);
    est_task_enabled = 0u;
    if ((observer_calib_ok(calib) != 0) && (calib->est.enable != 0u)) {
        est_task_enabled = 1u;
    }
    for (i = 0u; i < 2u; i++) {
        est_task_acc[i].tm = 0;
        est_task_acc[i].wm = 0;
        est_task_acc[i].brake = EST_BRAKE_UNKNOWN;
        estimator_result_reset(calib, &est_task_res[i]);
    }
}

void est_task_run(const obs_calib_t *calib, uint32_t k)
{
    uint32_t j = k & 1u;
    estimator_block(&est, calib, &est_task_acc[j], &est_task_res[j]);
}
