/* The QEMU board's replay machinery, shared by its HAL (hal_mps2.c, the interrupt side) and
 * main.c (the background loop): a ring of samples streamed in from the host by semihosting,
 * a ring of outputs streamed back, and the instruction statistics of the interrupt.
 *
 * Each ring has one writer and one reader, on opposite sides of the interrupt; the indices
 * run freely (uint32_t) and are masked on use. The interrupt consumes a sample only when the
 * next one is there and the output ring has room, so the results never depend on timing: a
 * starved interrupt just returns and the sample waits for the next period. */
#ifndef REPLAY_H
#define REPLAY_H

#include <stdint.h>
#include "mps2.h"
#include "observer.h"

#define IN_RING 4096u    /* samples, power of two */
#define OUT_RING 2048u   /* outputs, power of two */

/* One record of the samples file (`target pack`): the converters' sample (currents, angle,
 * voltages, winding temperature) and the brake-light switch of the same period (HAL_BRAKE_*),
 * 24 bytes. */
typedef struct {
    obs_sample_t s;
    uint16_t brake;
} replay_sample_t;
typedef char replay_sample_is_24_bytes[sizeof(replay_sample_t) == 24u ? 1 : -1];

typedef struct {
    replay_sample_t in[IN_RING];
    obs_output_t out[OUT_RING];
    volatile uint32_t in_head, in_tail;    /* background writes head, interrupt tail */
    volatile uint32_t out_head, out_tail;  /* interrupt writes head, background tail */
    volatile uint32_t keep_outputs;        /* 0: outputs are not streamed back (bench) */
    volatile uint32_t starved;             /* periods with no sample or no room */
} replay_t;

extern replay_t replay;

/* The ring contents are plain memory: keep the compiler from moving their accesses across the
 * volatile index that publishes them (one core, so no hardware barrier is needed). */
static inline void replay_barrier(void)
{
    __asm__ volatile("" ::: "memory");
}

/* Instructions between two reads of TIMER1 (25 MHz) under qemu -icount shift=N: a tick is
 * 40 ns and an instruction 2^N ns. N comes from the command line (shift=N, default 7, where
 * an instruction is exactly 3.2 ticks and the count is exact). */
#define QEMU_NS_PER_TICK 40u
extern uint32_t icount_shift;

/* Histogram of instruction counts, for min / median / max without storing every value. */
#define HIST_BINS 2048u
typedef struct {
    uint32_t bin[HIST_BINS];   /* bin[HIST_BINS - 1] collects everything above */
    uint32_t n, min, max;
} hist_t;

void hist_add(hist_t *h, uint32_t v);
uint32_t hist_median(const hist_t *h);

/* Free-running 25 MHz ticks (TIMER1 counts down; this counts up). */
static inline uint32_t replay_ticks(void)
{
    return ~TIMER1->VALUE;
}

static inline uint32_t ticks_to_insns(uint32_t ticks)
{
    uint64_t ns = (uint64_t)ticks * QEMU_NS_PER_TICK;
    uint32_t half = 1u << (icount_shift - 1u);   /* to the nearest instruction */
    return (uint32_t)((ns + (uint64_t)half) >> icount_shift);
}

/* The whole task per interrupt (HAL reads, step, publish, sink), measured by the HAL. */
extern hist_t task_insns;
/* Periods whose hal_brake_read() said pressed: the statistics line shows that the switch got
 * through the samples file to the HAL. */
extern uint32_t brake_pressed;
/* The sum (mod 2^32) of every period's va_cnt + vb_cnt + vc_cnt + vdc_cnt (has_v = 1) and
 * winding_c16 (not INT16_MIN) from hal_voltages_read(): they got through too. */
extern uint32_t volts_sum;

/* Called from the interrupt with each period's output (the PWM task's hook). */
void replay_sink(const obs_output_t *out);

#endif
