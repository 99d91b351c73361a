/* The XCP slave (firmware/comm/xcp.h) on a board: the memory it serves, the two calibration
 * pages and their swap, the events' latched views, and the pacing of its DTOs on the bus. The
 * same on every board; a board gives it the frames it receives on can_calib.xcp_cmd_id and a
 * function that sends a frame, and calls xcp_port_poll() from its background loop.
 *
 * The objects an A2L addresses (calib --a2l reads their symbols): xcp_view, the outputs' view
 * (the last block's output, as latched for event 0); xcp_cal_work, the working page (the
 * image page 1 runs: a copy of obs_calib at start, then each accepted download); xcp_epk, the
 * EPK; obs_calib, the reference page (flash). The PWM task never runs from xcp_cal_work
 * itself: an accepted image is copied into one of two buffers of its own, so that the next
 * download never writes under the running calibration. */
#ifndef XCP_PORT_H
#define XCP_PORT_H

#include <stdint.h>
#include "bg_task.h"
#include "can_msg.h"
#include "observer.h"

extern obs_output_t xcp_view;
extern obs_calib_t xcp_cal_work;
#define XCP_EPK_SIZE 20u
extern const char xcp_epk[XCP_EPK_SIZE];

/* The PWM side's latch of event 0, the block's last sample (see xcp_port_latch). */
typedef struct {
    uint32_t countdown;     /* samples until the next block's last */
    uint32_t sample;        /* the latched sample's index */
    volatile uint32_t n;    /* latches so far */
} xcp_latch_t;
extern xcp_latch_t xcp_block_latch;

/* From the PWM task's hook, every sample, its index and output: at each block's last sample
 * (the hook runs from sample 0 on) a copy of the output into xcp_view, then the count. Inline
 * and one struct copy, on one sample in BG_TASK_DECIM. */
static inline void xcp_port_latch(uint32_t sample, const obs_output_t *o)
{
    xcp_latch_t *const l = &xcp_block_latch;
    if (l->countdown != 0u) {
        l->countdown--;
    } else {
        l->countdown = BG_TASK_DECIM - 1u;
        obs_output_copy(&xcp_view, o);
        l->sample = sample;
        can_barrier();
        l->n = l->n + 1u;
    }
}

/* Sends one frame with len data bytes (0..8) on the bus. Background context. */
typedef void (*xcp_port_send_fn)(const can_frame_t *f, uint32_t len);

/* The DAQ clock: PWM samples since start, now. */
typedef uint32_t (*xcp_port_clock_fn)(void);

/* Start the slave: pages on the reference, no download, no DAQ. After pwm_task_init(). */
void xcp_port_init(const can_calib_t *cc, xcp_port_send_fn send, xcp_port_clock_fn now);

/* A received frame: one on the command identifier is a command, answered at once; any other
 * is not the slave's and is ignored (returns 0; 1 if it was a command). */
uint32_t xcp_port_rx(uint32_t id, const uint8_t *data, uint32_t len);

/* The background's turn, every loop: a page the master selected goes to the PWM task, the
 * events that happened since the last call (event 0 from xcp_block_latch, event 1 from the
 * CAN schedule's latched cycle) become DAQ samples, and queued DTOs go out within half the
 * bus (docs/xcp.md "Bus load"). Returns 1 if it did anything, else 0. */
uint32_t xcp_port_poll(const can_tx_t *tx);

/* For the board's statistics: event samples lost because the background was too late for a
 * latch (its copy overwritten), DTOs dropped by the slave, calibrations swapped in and since
 * when. */
typedef struct {
    uint32_t events_lost;
    uint32_t dto_dropped;
    uint32_t swaps;
    uint32_t swap_block;   /* the first block the running calibration ran */
} xcp_port_stats_t;
void xcp_port_stats(xcp_port_stats_t *st);

#endif
