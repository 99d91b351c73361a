/* The background task (see bg_task.h). */
#include "bg_task.h"

#include "est_task.h"
#include "pwm_task.h"

static const obs_calib_t *bg_calib;   /* what the background modules run with */
static uint32_t done;       /* blocks run: the next one to run is block `done` */
static uint32_t overruns;

void bg_task_init(const obs_calib_t *c)
{
    bg_calib = c;
    done = 0u;
    overruns = 0u;
}

/* The background work for block k (its accumulators are acc[k & 1], its results res[k & 1]).
 * Kept out of line, so that `make bench-target` can count its instructions per call. */
#if defined(__GNUC__)
__attribute__((noinline))
#endif
void bg_task_run(uint32_t k)
{
    pwm_task_bg_run(k);          /* the diagnosis's turn evaluations */
    est_task_run(bg_calib, k);   /* the estimators */
}

uint32_t bg_task_poll(void)
{
    uint32_t n = 0u;
    uint32_t closed = pwm_task_blocks();
    while (done != closed) {
        /* block `done` closed when pwm_task_blocks() became done + 1; the interrupt is in
         * block `closed` now, and may use this run's results from block done + 2 on */
        if ((closed - done) > 1u) {
            overruns++;
        }
        bg_task_run(done);
        done++;
        n++;
        closed = pwm_task_blocks();
    }
    return n;
}

uint32_t bg_task_done(void)
{
    return done;
}

uint32_t bg_task_overruns(void)
{
    return overruns;
}
