/* When to feed the watchdog: only when both rates made progress since the last feed, the PWM
 * task (its block counter, pwm_task_blocks) and the background (its blocks run, bg_task_done).
 * A stalled interrupt, a background stuck in a loop or starved by a flood of interrupts, and a
 * main loop that no longer runs all end in the watchdog's reset; a feed from a timer interrupt
 * would hide the first two. Board-independent: the board's main loop asks, and feeds its own
 * watchdog (board/README.md, "Watchdog"). */
#ifndef WDOG_GATE_H
#define WDOG_GATE_H

#include <stdint.h>

typedef struct {
    uint32_t blocks;   /* pwm_task_blocks() at the last feed */
    uint32_t done;     /* bg_task_done() at the last feed */
    uint32_t feeds;    /* feeds so far */
} wdog_gate_t;

/* Start from the counters as they are now. */
void wdog_gate_init(wdog_gate_t *g, uint32_t blocks, uint32_t done);

/* 1 (feed now) if both counters moved since the last 1, else 0. */
uint32_t wdog_gate_due(wdog_gate_t *g, uint32_t blocks, uint32_t done);

#endif
