/* The XCP slave (firmware/comm/xcp.h) on a board: the memory it serves, the two calibration
 * pages and their swap, the events' latched views, the receive budget and the pacing of its
 * DTOs on the bus. The same on every board and in the host's replay (replay --can-rx): the
 * caller gives it the frames it receives, where each region is, a function that sends a frame
 * and the DAQ clock, and calls xcp_port_poll() from its background loop.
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

/* The regions the master reaches, in this order (host_sim/io/a2l.h's symbols' order). */
#define XCP_PORT_VIEW 0u       /* xcp_view */
#define XCP_PORT_CAL_WORK 1u   /* xcp_cal_work, the working page */
#define XCP_PORT_CAL_REF 2u    /* the reference page: obs_calib on a board */
#define XCP_PORT_EPK 3u        /* xcp_epk */
#define XCP_PORT_EST 4u        /* the estimators' state (est_task_state()) */
#define XCP_PORT_REGIONS 5u

/* Where region `region`'s object `obj` is for the master: its XCP address into *addr, and its
 * bytes as the slave's region pointer (returned; written only where the region is writable).
 * A board: the object's own address (board/common/xcp_board.c); the host, whose pointers do
 * not fit in 32 bits: a map (host_sim/hal/xcp_host.c), so that one master's script can run
 * on both. */
typedef uint8_t *(*xcp_port_locate_fn)(uint32_t region, const void *obj, uint32_t *addr);

/* Start the slave: pages on the reference `ref` (a board's obs_calib), no download, no DAQ.
 * After pwm_task_init(). */
void xcp_port_init(const can_calib_t *cc, const obs_calib_t *ref, xcp_port_locate_fn locate,
                   xcp_port_send_fn send, xcp_port_clock_fn now);

/* Commands the slave takes in one block (docs/xcp.md "Receive load"): a master waits for each
 * answer, so it never has more than one in flight; a flood of them costs the background at
 * most this many commands' work (and answers) a block, whatever the bus carries. */
#define XCP_PORT_CMDS_PER_BLOCK 2u

/* A received frame: one on the command identifier is a command, answered at once, unless the
 * block's XCP_PORT_CMDS_PER_BLOCK are taken (then dropped, unanswered, and counted); any other
 * is not the slave's and is ignored (returns 0; 1 if it was a command). */
uint32_t xcp_port_rx(uint32_t id, const uint8_t *data, uint32_t len);

/* The background's turn, every loop: a page the master selected goes to the PWM task, the
 * events that happened since the last call (event 0 from xcp_block_latch, event 1 from the
 * CAN schedule's latched cycle) become DAQ samples, and queued DTOs go out within half the
 * bus (docs/xcp.md "Bus load"). Returns 1 if it did anything, else 0. */
uint32_t xcp_port_poll(const can_tx_t *tx);

/* For the board's statistics: event samples lost because the background was too late for a
 * latch (its copy overwritten), DTOs dropped by the slave, commands taken and dropped (beyond
 * the block's budget), calibrations swapped in and since when. */
typedef struct {
    uint32_t events_lost;
    uint32_t dto_dropped;
    uint32_t cmds;
    uint32_t cmds_dropped;
    uint32_t swaps;
    uint32_t swap_block;   /* the first block the running calibration ran */
} xcp_port_stats_t;
void xcp_port_stats(xcp_port_stats_t *st);

#endif
