/* The PWM-period work shared by every board and the host (see pwm_task.h). */
#include "pwm_task.h"

#include <stddef.h>
#include "est_task.h"
#include "hal.h"

static obs_state_t state;
diag_state_t pwm_task_diag;   /* fault diagnosis, run right after each observer step */
static pwm_task_hook_fn hook;
/* This period's estimates (pwm_task.h). Static storage, like the sample below, to keep them
 * off the interrupt stack (its budget is 128 B, board/README.md). */
obs_output_t pwm_task_out;

/* The slots (bg_task.h): aligned for the estimators' block copies (est_task.h). */
typedef char task_slot_keeps_alignment[((sizeof(task_slot_t) % TASK_SLOT_ALIGN) == 0u) ? 1 : -1];
/* The switch goes from hal_brake_read() to the estimators as it is: the estimators' own names
 * (firmware/ includes no HAL) must be the HAL's values. */
typedef char brake_values_are_the_hals[((EST_BRAKE_RELEASED == HAL_BRAKE_RELEASED) &&
                                        (EST_BRAKE_PRESSED == HAL_BRAKE_PRESSED) &&
                                        (EST_BRAKE_UNKNOWN == HAL_BRAKE_UNKNOWN)) ? 1 : -1];
__attribute__((aligned(TASK_SLOT_ALIGN))) task_slot_t pwm_task_slot[2];

/* What the interrupt reads at every sample, together, so that it costs one base address and
 * one LDM: its position in the block (the current block's slot part of the diagnosis, which
 * diag_step reads through a pointer, and the samples into the block), the slot's part of the
 * estimators and whether their results replace the observer's (est_task_init), the accepted
 * calibration (NULL: refused). Both slot parts are of &pwm_task_slot[blocks & 1]. */
typedef struct {
    diag_pos_t pos;
    est_task_slot_t *est;
    uint32_t est_enabled;
    const obs_calib_t *calib;
} pwm_task_isr_t;
static pwm_task_isr_t isr;
static volatile uint32_t blocks;   /* blocks closed (bg_task.h) */
/* An accepted calibration the background asked for (pwm_task_calib_next), taken at the next
 * block's close; NULL: none pending. */
static const obs_calib_t *volatile calib_next;
static volatile uint32_t calib_from;   /* the first block run with isr.calib */
static volatile uint32_t swaps;
/* The run-time check's requests (pwm_task_calib_fail): OBS_ST_CALIB_* bits to refuse the
 * running calibration with at the next close (0: none), and the refusals so far. */
static volatile uint32_t refuse_st;
static volatile uint32_t refusals;
static const obs_calib_t *home;   /* the calibration init accepted (a board's flash page) */
static uint32_t est_on;           /* est_task_init's answer for it */

/* Block b's slot becomes the current one, and the torque's factor of iq the background
 * left in it (the flux map at block b - 2's last current) the observer's. */
static void slot_start(uint32_t b)
{
    task_slot_t *const slot = &pwm_task_slot[b & 1u];
    isr.pos.blk = &slot->diag;
    isr.est = &slot->est;
    observer_set_torque_k(&state, slot->est.acc.tm_k);
}

void pwm_task_init(const obs_calib_t *c)
{
    uint32_t st;
    uint32_t i;
    const obs_calib_t *const ok = calib_accept(c, &st);
    observer_init(&state, ok);
    diag_init(&pwm_task_diag, ok, st, &isr.pos);
    isr.calib = ok;
    isr.est_enabled = est_task_init(ok);
    home = ok;
    est_on = isr.est_enabled;
    for (i = 0u; i < 2u; i++) {
        est_task_slot_reset(ok, &pwm_task_slot[i].est);
        diag_blk_reset(&pwm_task_slot[i].diag);
        pwm_task_slot[i].est.acc.tm_k = (ok != NULL) ? ok->tm_k_iq : 0;
    }
    slot_start(0u);
    isr.pos.phase = 0u;
    calib_next = NULL;
    calib_from = 0u;
    swaps = 0u;
    refuse_st = 0u;
    refusals = 0u;
    blocks = 0u;
}

/* Every module follows the calibration the background asked for, keeping its state (the
 * estimators' state needs no change: the switch that turns them on is the same). Between
 * two blocks: the background has finished the run of the block before (else it overran) and
 * has not begun this one's, which will see the new calibration, as the next sample will.
 * A refusal (pwm_task_calib_fail) stops using the running one: the observer is stepped with
 * NULL, another pointer than its own, and outputs zeros (observer.h), the diagnosis reports
 * why; its state stays, for the flash page to go on from (pwm_task_calib_fallback), which the
 * status then tells (OBS_ST_CALIB_FALLBACK) until another calibration is chosen. */
#if defined(__GNUC__)
__attribute__((noinline))   /* out of line: the rare path's registers stay out of pwm_task_run's */
#endif
static void calib_swap(const obs_calib_t *c, uint32_t b)
{
    const uint32_t st = refuse_st;
    if (st != 0u) {
        diag_refuse(&pwm_task_diag, st);
        isr.calib = NULL;
        isr.est_enabled = 0u;
        refuse_st = 0u;
        refusals = refusals + 1u;
    } else {
        diag_note(&pwm_task_diag, (isr.calib == NULL) ? OBS_ST_CALIB_FALLBACK : 0u);
        observer_set_calib(&state, c);
        pwm_task_slot[b & 1u].est.acc.tm_k = c->tm_k_iq;   /* not the old calibration's map, from run b - 2 */
        diag_set_calib(&pwm_task_diag, c);
        isr.calib = c;
        isr.est_enabled = est_on;
        swaps = swaps + 1u;
    }
    calib_from = b;
    calib_next = NULL;
}

void pwm_task_run(void)
{
    static obs_sample_t in;
    pwm_task_isr_t t = isr;   /* (not const: cppcheck reads its pointers' use as a cast) */
    hal_currents_read(&in);
    in.theta_cnt = hal_angle_read();
    observer_step(&state, t.calib, &in, &pwm_task_out);
    diag_step(&pwm_task_diag, t.calib, &in, &pwm_task_out);
    est_task_sample(t.est, t.est_enabled, &pwm_task_out);
    if (hook != NULL) {
        hook();
    }
    if (t.pos.phase == (BG_TASK_DECIM - 1u)) {   /* the block's last sample: close it */
        const uint32_t b = blocks + 1u;
        const obs_calib_t *const c = calib_next;
        est_task_close(t.est, hal_brake_read(), in.theta_cnt, &pwm_task_out);
        if (c != NULL) {
            calib_swap(c, b);
        }
        slot_start(b);
        isr.pos.phase = 0u;
        blocks = b;
    } else {
        if (t.pos.phase == EST_TASK_VOLT_PHASE) {   /* (not on the close's path: est_task.h) */
            hal_voltages_read(est_task_volt_sample(t.est));
            est_task_volt(t.est, in.theta_cnt, &pwm_task_out);
        }
        isr.pos.phase = t.pos.phase + 1u;
    }
}

uint32_t pwm_task_blocks(void)
{
    return blocks;
}

const obs_calib_t *pwm_task_calib(void)
{
    return isr.calib;
}

int pwm_task_calib_next(const obs_calib_t *c)
{
    const obs_calib_t *const now = isr.calib;
    int r = -1;
    if ((calib_next == NULL) && (now != NULL) && (calib_accept(c, NULL) != NULL) &&
        (c->est.enable == now->est.enable)) {
        calib_next = c;
        r = 0;
    }
    return r;
}

int pwm_task_calib_fail(uint32_t st)
{
    const obs_calib_t *const now = isr.calib;
    int r = -1;
    if ((now != NULL) && (st != 0u)) {
        /* the request first: a close between the two stores then swaps to `now` itself (no
         * change), and the check's next pass asks again; the other order could refuse at one
         * close and swap the bad calibration back in at the next */
        calib_next = now;
        refuse_st = st;
        r = 0;
    }
    return r;
}

int pwm_task_calib_fallback(void)
{
    int r = -1;
    if ((isr.calib == NULL) && (home != NULL) && (calib_next == NULL)) {
        calib_next = home;
        r = 0;
    }
    return r;
}

const obs_calib_t *pwm_task_calib_home(void)
{
    return home;
}

uint32_t pwm_task_calib_refusals(void)
{
    return refusals;
}

uint32_t pwm_task_calib_pending(void)
{
    return (calib_next != NULL) ? 1u : 0u;
}

uint32_t pwm_task_calib_block(void)
{
    return calib_from;
}

uint32_t pwm_task_calib_swaps(void)
{
    return swaps;
}

void pwm_task_set_hook(pwm_task_hook_fn h)
{
    hook = h;
}
