/* NUCLEO-G474RE firmware: the observer in the ADC1 end-of-injected-sequence interrupt, the
 * telemetry frames on USART2 (the ST-LINK virtual COM port) and the CAN messages on FDCAN1
 * from the background loop. */
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "bg_task.h"
#include "can_msg.h"
#include "cortex_m.h"
#include "fdcan.h"
#include "hal.h"
#include "pwm_task.h"
#include "snapshot.h"
#include "telemetry.h"
#include "xcp_board.h"
#include "xcp_port.h"

/* Written by the interrupt, read by the loop: in CCM SRAM with the rest of the interrupt's data. */
__attribute__((section(".ccm_bss"))) static snapshot_t snap;
/* The CAN schedule: the hook latches each due sample, the loop packs and sends it. */
__attribute__((section(".ccm_bss"))) static can_tx_t can_tx;
__attribute__((section(".ccm_bss"))) static uint32_t snap_due;  /* telemetry_due's countdown */
__attribute__((section(".ccm_bss"))) static volatile uint32_t samples;   /* PWM periods since start */

/* The PWM task's hook: hand one output in TELEMETRY_DECIM to the background loop through the
 * snapshot (telemetry.h), and the CAN cycle's sample to the CAN schedule. */
__attribute__((section(".ccm_text"))) static void publish(void)
{
    const obs_output_t *out = pwm_task_output();
    const uint32_t k = samples;
    if (telemetry_due(&snap_due) != 0) {
        snapshot_publish(&snap, out);
    }
    can_tx_latch(&can_tx, k, out);
    xcp_port_latch(k, out);
    samples = k + 1u;
}

/* The XCP slave's DAQ clock: the sample the PWM task is at. */
static uint32_t samples_now(void)
{
    return samples;
}

/* Every received command to the XCP slave (the acceptance filter passes only those). */
static bool xcp_receive(void)
{
    can_frame_t f;
    uint32_t len;
    bool got = false;
    while (fdcan_rx(&f, &len) != 0u) {
        (void)xcp_port_rx(f.id, f.data, len);
        got = true;
    }
    return got;
}

int main(void)
{
    telemetry_t t;
    SCB_VTOR = (uint32_t)(uintptr_t)vector_table;
    snapshot_init(&snap);
    telemetry_init(&t);
    snap_due = telemetry_init_due();
    can_tx_init(&can_tx, &can_calib);
    hal_init(&obs_calib);
    pwm_task_init(&obs_calib);
    bg_task_init();
    pwm_task_set_hook(publish);
    xcp_port_init(&can_calib, &obs_calib, xcp_board_locate, fdcan_send_len, samples_now);
    hal_pwm_task_register(pwm_task_run);
    for (;;) {
        bool busy = bg_task_poll() != 0u;
        busy = xcp_receive() || busy;
        /* the slave's events first: they read the CAN cycle can_tx_poll is about to send */
        busy = (xcp_port_poll(&can_tx) != 0u) || busy;
        busy = (can_tx_poll(&can_tx, fdcan_send, NULL) != 0) || busy;
        fdcan_pump();
        busy = (telemetry_poll(&t, &snap) != 0) || busy;
        if (!busy) {
            cpu_wfi();   /* the next PWM interrupt brings a new output */
        }
    }
}
