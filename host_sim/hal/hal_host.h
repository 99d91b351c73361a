/* The host's board: hal.h played from a recording (host_sim/hal/hal_host.c), plus its extras.
 * The "interrupt" is a loop over a recording. Attach a reader, register the PWM task as a board
 * would, then hal_host_run() fires the task once per sample, with hal_currents_read() and
 * hal_angle_read() returning that sample's counts. */
#ifndef HAL_HOST_H
#define HAL_HOST_H

#include <stddef.h>
#include <stdint.h>
#include "hal.h"
#include "recording.h"

/* The recording the next hal_host_run() plays (not owned: the caller closes it). */
void hal_host_attach(rec_reader_t *r);

/* Fire the registered task once per sample until the end of the recording, or until
 * `max_samples` have run (0 = no limit). 0, or -1 with `err` filled (bad input, from the
 * reader's message; no reader attached or no task registered). */
int hal_host_run(uint64_t max_samples, char *err, size_t errlen);

/* The sample being processed (valid inside the task and its hooks, and after the run for
 * the last one while the reader is open: the index and the time are asked from it): its index
 * from 0, its time, its counts. */
uint64_t hal_host_index(void);
double hal_host_time_s(void);
const obs_sample_t *hal_host_sample(void);

/* The board's main loop between two samples: called after each sample's task and
 * bg_task_poll() (NULL, the default: nothing more). The replay's CAN schedule and XCP slave
 * run there, where a board's background loop runs them. */
typedef void (*hal_host_loop_fn)(void);
void hal_host_loop(hal_host_loop_fn fn);

/* Where hal_telemetry_write() goes (NULL, the default, discards it). */
typedef void (*hal_host_sink_fn)(const uint8_t *buf, uint32_t len);
void hal_host_telemetry(hal_host_sink_fn sink);

#endif
