/* NUCLEO-G474RE firmware: the observer in the ADC1 end-of-injected-sequence interrupt, the
 * telemetry frames on USART2 (the ST-LINK virtual COM port) from the background loop. */
#include <stdint.h>

#include "bg_task.h"
#include "cortex_m.h"
#include "hal.h"
#include "pwm_task.h"
#include "snapshot.h"
#include "telemetry.h"

extern const obs_calib_t obs_calib;

/* Written by the interrupt, read by the loop: in CCM SRAM with the rest of the interrupt's data. */
__attribute__((section(".ccm_bss"))) static snapshot_t snap;

/* The PWM task's hook: hand each output to the background loop through the snapshot. */
__attribute__((section(".ccm_text"))) static void publish(void)
{
    snapshot_publish(&snap, pwm_task_output());
}

int main(void)
{
    telemetry_t t;
    SCB_VTOR = (uint32_t)(uintptr_t)vector_table;
    snapshot_init(&snap);
    telemetry_init(&t);
    hal_init(&obs_calib);
    pwm_task_init(&obs_calib);
    pwm_task_set_hook(publish);
    hal_pwm_task_register(pwm_task_run);
    for (;;) {
        if ((bg_task_poll() == 0u) && (telemetry_poll(&t, &snap) == 0)) {
            cpu_wfi();   /* the next PWM interrupt brings a new output */
        }
    }
}
