/* hal.h for the QEMU board: the "converters" are the replay ring (replay.h), the PWM-period
 * interrupt is CMSDK TIMER0 at pwm_hz, timing is TIMER1 free-running, telemetry is UART0. */
#include "hal.h"

#include <stdbool.h>
#include <stddef.h>
#include "cortex_m.h"
#include "mps2.h"
#include "replay.h"

replay_t replay;
hist_t task_insns;
uint32_t brake_pressed;
uint32_t volts_sum;
uint32_t icount_shift = 7u;

static hal_task_fn task;
static replay_sample_t current;   /* the sample of the running period */
static uint32_t period_ticks;

void hal_init(const obs_calib_t *calib)
{
    mps2_uart_init();
    period_ticks = MPS2_CLK_HZ / calib->pwm_hz;   /* 1250 at 20 kHz */
    TIMER1->CTRL = 0;
    TIMER1->RELOAD = 0xFFFFFFFFu;
    TIMER1->VALUE = 0xFFFFFFFFu;
    TIMER1->CTRL = TIMER_CTRL_EN;
}

void hal_pwm_task_register(hal_task_fn t)
{
    task = t;
    TIMER0->CTRL = 0;
    TIMER0->RELOAD = period_ticks - 1u;
    TIMER0->VALUE = period_ticks - 1u;
    TIMER0->INTSTATUS = 1u;
    nvic_enable(TIMER0_IRQN, 0);
    TIMER0->CTRL = TIMER_CTRL_EN | TIMER_CTRL_IRQEN;
}

void hal_currents_read(obs_sample_t *s)
{
    s->ia_cnt = current.s.ia_cnt;
    s->ib_cnt = current.s.ib_cnt;
    s->ic_cnt = current.s.ic_cnt;
    s->three_phase = current.s.three_phase;
}

/* va_cnt .. winding_c16 are the sample's last 12 bytes: one copy, three (unaligned) words. */
typedef char voltages_are_the_last_12_bytes[((offsetof(obs_sample_t, winding_c16) -
                                              offsetof(obs_sample_t, va_cnt)) == 10u) &&
                                            (sizeof(obs_sample_t) == 22u) ? 1 : -1];
void hal_voltages_read(obs_sample_t *s)
{
    __builtin_memcpy(&s->va_cnt, &current.s.va_cnt, 12u);
}

uint16_t hal_angle_read(void)
{
    return current.s.theta_cnt;
}

uint16_t hal_brake_read(void)
{
    return current.brake;
}

uint32_t hal_cycles(void)
{
    return replay_ticks();
}

uint32_t hal_cycles_hz(void)
{
    return MPS2_CLK_HZ;
}

void hal_telemetry_write(const uint8_t *buf, uint32_t len)
{
    mps2_uart_write(UART0, buf, len);
}

void replay_sink(const obs_output_t *out)
{
    if (replay.keep_outputs != 0u) {
        obs_output_copy(&replay.out[replay.out_head & (OUT_RING - 1u)], out);
        replay_barrier();
        replay.out_head = replay.out_head + 1u;
    }
}

/* The voltages and winding temperature hal_voltages_read gave this period, summed (outside the
 * timing): for the statistics line. */
__attribute__((noinline)) static void volts_add(void)
{
    obs_sample_t v;
    hal_voltages_read(&v);
    if (v.has_v != 0u) {
        volts_sum += (uint32_t)v.va_cnt + v.vb_cnt + v.vc_cnt + v.vdc_cnt;
    }
    if (v.winding_c16 != INT16_MIN) {
        volts_sum += (uint32_t)(int32_t)v.winding_c16;
    }
}

void TIMER0_IRQHandler(void)
{
    uint32_t tail = replay.in_tail;
    TIMER0->INTSTATUS = 1u;
    if ((tail == replay.in_head) || ((replay.out_head - replay.out_tail) >= OUT_RING)) {
        replay.starved = replay.starved + 1u;
    } else {
        uint32_t t0;
        uint32_t t1;
        replay_barrier();
        current = replay.in[tail & (IN_RING - 1u)];
        t0 = replay_ticks();
        task();
        t1 = replay_ticks();
        hist_add(&task_insns, ticks_to_insns(t1 - t0));
        replay.in_tail = tail + 1u;
        brake_pressed += (hal_brake_read() == HAL_BRAKE_PRESSED) ? 1u : 0u;   /* outside the timing */
        volts_add();
    }
}

void hist_add(hist_t *h, uint32_t v)
{
    h->bin[(v < HIST_BINS) ? v : (HIST_BINS - 1u)]++;
    if ((h->n == 0u) || (v < h->min)) {
        h->min = v;
    }
    if (v > h->max) {
        h->max = v;
    }
    h->n++;
}

uint32_t hist_median(const hist_t *h)
{
    uint32_t i, seen = 0;
    uint32_t median = HIST_BINS - 1u;
    bool found = false;
    for (i = 0; (i < HIST_BINS) && !found; i++) {
        seen += h->bin[i];
        if ((2u * seen) >= h->n) {
            median = i;
            found = true;
        }
    }
    return median;
}
