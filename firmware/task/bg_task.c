/* The background task (see bg_task.h). */
#include "bg_task.h"

#include <stddef.h>
#include "fluxmap.h"
#include "pwm_task.h"

/* The diagnosis' part of a slot holds one block of samples (diag.h). */
typedef char diag_block_is_bg_block[(DIAG_BLOCK == BG_TASK_DECIM) ? 1 : -1];

static uint32_t done;       /* blocks run: the next one to run is block `done` */
static uint32_t overruns;

void bg_task_init(void)
{
    done = 0u;
    overruns = 0u;
}

/* The background work for block k, on its slot (and the diagnosis on the previous block's
 * too: a verdict of it not yet taken in by the interrupt). Kept out of line, so that
 * `make bench-target` can count its instructions per call. */
#if defined(__GNUC__)
__attribute__((noinline))
#endif
void bg_task_run(uint32_t k)
{
    task_slot_t *const slot = &pwm_task_slot[k & 1u];
    const obs_calib_t *const c = pwm_task_calib();
    const int16_t *const dq = slot->diag.log[DIAG_BLOCK - 1u].dq;   /* the block's last id, iq */
    diag_bg_run(&pwm_task_diag, k, &slot->diag, &pwm_task_slot[(k - 1u) & 1u].diag);
    est_task_run(c, &slot->est);
    if (c != NULL) {
        slot->tm_k_iq = fluxmap_tm_k_iq(c, dq[0], dq[1], c->tm_k_iq);
    }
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
