/* UART1 of the QEMU board as an SLCAN (Lawicel) adapter on the board's CAN bus, both ways:
 * the board's frames go out as "t" lines, a master's commands come in (board/README.md,
 * "UART1: SLCAN"). Background loop only. */
#ifndef SLCAN_H
#define SLCAN_H

#include <stdint.h>
#include "can_msg.h"

/* A received standard frame (len 0..8 data bytes); returns 1 if it was for the board. */
typedef uint32_t (*slcan_rx_fn)(uint32_t id, const uint8_t *data, uint32_t len);

/* The channel starts open with time stamps on: without a master the UART carries the board's
 * frames exactly as before it could receive. */
void slcan_init(slcan_rx_fn rx);

/* Read what UART1 received and answer each complete command (CR done, BEL refused). Returns
 * 1 if it read anything, else 0. */
uint32_t slcan_poll(void);

/* A frame of len bytes as a "t" line, stamped with ms (if time stamps are on), while the
 * channel is open; dropped while it is closed. */
void slcan_send(const can_frame_t *f, uint32_t len, uint32_t ms);

/* Bytes lost: the UART's overrun flag and lines longer than any command. */
uint32_t slcan_rx_lost(void);

/* Lines received (each answered: CR or BEL). */
uint32_t slcan_rx_lines(void);

#endif
