/* The background task (see bg_task.h). */
#include "bg_task.h"

#include <stddef.h>
#include "calib_scan.h"
#include "fluxmap.h"
#include "pwm_task.h"

/* The diagnosis' part of a slot holds one block of samples (diag.h). */
typedef char diag_block_is_bg_block[(DIAG_BLOCK == BG_TASK_DECIM) ? 1 : -1];

static uint32_t done;       /* blocks run: the next one to run is block `done` */
static uint32_t overruns;
static calib_scan_t scan;   /* the run-time check of the running calibration */
static const obs_calib_t *failed;   /* the last calibration it refused (NULL: none) */

void bg_task_init(void)
{
    done = 0u;
    overruns = 0u;
    calib_scan_start(&scan, NULL);
    failed = NULL;
}

/* One slice of the running calibration's CRC (calib_scan.h); a mismatch refuses it from the
 * next block on. Refused, the flash page (the one init accepted) is checked in its place,
 * unless it was the one refused, and runs again after a whole pass that matched. */
static void calib_watch(void)
{
    const obs_calib_t *const run = pwm_task_calib();
    const obs_calib_t *const home = pwm_task_calib_home();
    const obs_calib_t *want = run;
    uint32_t r;
    if ((run == NULL) && (failed != NULL) && (failed != home)) {
        want = home;
    }
    if (want != scan.calib) {
        calib_scan_start(&scan, want);
    }
    r = calib_scan_step(&scan, CALIB_SCAN_SLICE);
    if (run != NULL) {
        if ((r == CALIB_SCAN_BAD) && (pwm_task_calib_fail(OBS_ST_CALIB_CRC) == 0)) {
            failed = run;
        }
    } else if (r == CALIB_SCAN_OK) {
        (void)pwm_task_calib_fallback();
    } else {
        /* refused at init, or the flash page's pass goes on */
    }
}

uint32_t bg_task_calib_passes(void)
{
    return scan.passes;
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
    if (c != NULL) {   /* refused at run time the estimators rest with the rest */
        q31_t k_flux;
        est_task_run(c, &slot->est);
        k_flux = est_task_state()->flux.k;   /* 0: the params' flux */
        slot->est.acc.tm_k = fluxmap_tm_k_iq(c, dq[0], dq[1], (k_flux != 0) ? k_flux : c->tm_k_iq);
    }
    calib_watch();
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
