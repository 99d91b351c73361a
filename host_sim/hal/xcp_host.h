/* The XCP slave on the host: firmware/comm/xcp_port.c itself, fed the frames of a candump log
 * (replay --can-rx) in the replay's main-loop turns and answering into its CAN log, so that a
 * calibration a master writes during a replay takes effect at the block it would on a board.
 *
 * Time: a frame stamped t (s from the recording's start, as replay --can-log stamps) reaches
 * the slave in the main-loop turn after the first sample whose time (can_sample_us) is t or
 * later: a board's background loop sees a frame that arrived during a PWM period after that
 * period's interrupt. The DAQ clock in that turn, and the stamp of what the slave sends, is the
 * samples run so far (k + 1 after sample k), as on the QEMU board.
 *
 * Addresses: the host's objects do not have 32-bit addresses, so each region gets one: those
 * of a board image's symbols (--xcp-syms, arm-none-eabi-nm -S of it: a master's script for
 * that image runs unchanged on the host), else XCP_HOST_BASE + i XCP_HOST_STRIDE for region i
 * of xcp_port.h's order. */
#ifndef XCP_HOST_H
#define XCP_HOST_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include "can_msg.h"
#include "observer.h"

#define XCP_HOST_BASE 0x20000000u
#define XCP_HOST_STRIDE 0x00010000u

/* Open the log of received frames rx_path and the symbols syms_path (NULL: the default map);
 * the slave starts on `ref` at the first turn and answers into log (NULL: nowhere). 0, or -1
 * with "PATH: why" in err. */
int xcp_host_open(const char *rx_path, const char *syms_path, const can_calib_t *cc,
                  const obs_calib_t *ref, FILE *log, char *err, size_t errlen);

/* From the PWM task's hook: the sample's index and output (the block latch of event 0). */
void xcp_host_latch(uint32_t sample, const obs_output_t *o);

/* The main-loop turn after sample k: the frames due go to the slave, then its poll (tx: the
 * CAN schedule, whose cycle is event 1). A swap of the running calibration is reported on
 * stderr as "replay: calibration crc32=N from block B", as the QEMU board's console does. */
void xcp_host_turn(uint64_t k, const can_tx_t *tx);

/* Close the log: 0, or -1 with "PATH:LINE: why" in err if a line of it was bad (the frames
 * after it were not delivered). */
int xcp_host_close(char *err, size_t errlen);

#endif
