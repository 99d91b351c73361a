/* NUCLEO-G474RE firmware: the observer in the ADC1 end-of-injected-sequence interrupt, the
 * telemetry frames on USART2 (the ST-LINK virtual COM port) and the CAN messages on FDCAN1
 * from the background loop; the IWDG fed from that loop while both tasks progress, the fault
 * record of the run before reported once at start (board/README.md, "Fault records"). */
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "bg_task.h"
#include "can_msg.h"
#include "cortex_m.h"
#include "fault.h"
#include "fdcan.h"
#include "hal.h"
#include "pwm_task.h"
#include "snapshot.h"
#include "stm32g474.h"
#include "telemetry.h"
#include "wdog_gate.h"
#include "xcp_board.h"
#include "xcp_port.h"

/* IWDG: LSI 32 kHz / 32 (PR = 3) = 1 ms a count, 100 counts: reset 100 ms after the last feed
 * (94 .. 108 ms over the LSI's tolerance, DS12288), a hundred background blocks. */
#define IWDG_PR_DIV32 3u
#define IWDG_RELOAD_100MS 99u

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

/* What caused this reset (RCC_CSR), whose flags are then cleared (RMVF) so that the next reset
 * shows its own. A software reset and a power-on also set PINRSTF (both drive NRST): checked
 * last. */
static uint32_t reset_cause(void)
{
    const uint32_t csr = RCC->CSR;
    uint32_t why = FAULT_RESET_UNKNOWN;
    if ((csr & (RCC_CSR_IWDGRSTF | RCC_CSR_WWDGRSTF)) != 0u) {
        why = FAULT_RESET_WATCHDOG;
    } else if ((csr & RCC_CSR_BORRSTF) != 0u) {
        why = FAULT_RESET_POWER;
    } else if ((csr & RCC_CSR_SFTRSTF) != 0u) {
        why = FAULT_RESET_SOFTWARE;
    } else if ((csr & RCC_CSR_PINRSTF) != 0u) {
        why = FAULT_RESET_PIN;
    } else {
        /* option-byte load or low-power reset: not a fault's */
    }
    RCC->CSR = csr | RCC_CSR_RMVF;
    return why;
}

/* The record of the run before, if any: one line on USART2, one EVO_FaultRecord frame. */
static void report_fault(uint32_t pending)
{
    if (pending != 0u) {
        static char line[FAULT_REC_LINE_MAX];   /* static: main's frame is within the budget */
        can_frame_t f;
        const uint32_t n = fault_rec_line(line, &fault_record);
        hal_telemetry_write((const uint8_t *)line, n);
        fault_rec_frame(&f, &fault_record, &can_calib);
        fdcan_send_len(&f, CAN_DLC);
        fault_rec_reported(&fault_record);
    }
}

/* Started last: from here on only the loop's feeds keep it from resetting (it cannot be stopped
 * but by a reset). Frozen while a debugger halts the core. */
static void iwdg_start(void)
{
    DBGMCU_APB1FZR1 |= DBGMCU_APB1FZR1_DBG_IWDG_STOP;
    IWDG->KR = IWDG_KEY_START;
    IWDG->KR = IWDG_KEY_UNLOCK;
    IWDG->PR = IWDG_PR_DIV32;
    IWDG->RLR = IWDG_RELOAD_100MS;
    while (IWDG->SR != 0u) {
        /* PR and RLR reach the LSI domain in a few of its cycles */
    }
    IWDG->KR = IWDG_KEY_RELOAD;
}

int main(void)
{
    telemetry_t t;
    wdog_gate_t gate;
    const uint32_t pending = fault_rec_boot(&fault_record, reset_cause());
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
    report_fault(pending);
    fault_mpu_guard();
    wdog_gate_init(&gate, pwm_task_blocks(), bg_task_done());
    iwdg_start();
    for (;;) {
        bool busy = bg_task_poll() != 0u;
        if (wdog_gate_due(&gate, pwm_task_blocks(), bg_task_done()) != 0u) {
            IWDG->KR = IWDG_KEY_RELOAD;
        }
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
