/* FDCAN1 of the G474 in classic CAN 2.0 mode: the CAN output of the estimates
 * (firmware/comm/can_msg.h) and the XCP slave's frames out, the XCP commands in, at 500 kbit/s on PA12 (TX) / PA11 (RX), AF9. The NUCLEO-G474RE has
 * no CAN transceiver: wire one (e.g. a 3.3 V TJA1051T/3 or SN65HVD230) to CN10 pins 12 (PA12,
 * to its TXD) and 14 (PA11, from its RXD), with 120 ohm at each end of the bus. */
#ifndef FDCAN_H
#define FDCAN_H

#include <stdint.h>
#include "can_msg.h"

/* Clocks, pins, bit timing; leaves the controller running (synchronised to the bus). */
void fdcan_init(void);

/* Queue a frame (background loop only); frames beyond the queue are dropped and counted. */
void fdcan_send(const can_frame_t *f, uint32_t sample, void *ctx);

/* Queue a frame of len data bytes (0..8), as fdcan_send. */
void fdcan_send_len(const can_frame_t *f, uint32_t len);

/* The next received frame (on can_calib.xcp_cmd_id, the acceptance filter's one), if any:
 * 1 and the frame and its length, else 0. Background loop only. */
uint32_t fdcan_rx(can_frame_t *f, uint32_t *len);

/* Move queued frames into the controller's Tx FIFO while it has room; call from every turn of
 * the background loop. */
void fdcan_pump(void);

typedef struct {
    uint32_t queued, sent, dropped;   /* frames */
    uint32_t bus_off;                 /* recoveries from bus off */
    uint32_t received, rx_lost;       /* frames read from Rx FIFO 0, lost to a full one */
} fdcan_stats_t;
extern fdcan_stats_t fdcan_stats;

#endif
