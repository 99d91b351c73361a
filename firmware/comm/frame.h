/* The telemetry frame: one published observer output on a byte stream (UART), framed so that
 * a receiver can start anywhere, resynchronise after noise and see lost frames.
 *
 *   offset size  field
 *   0      2     sync 0xA5 0x5A
 *   2      1     version (FRAME_VERSION)
 *   3      1     payload length in bytes (FRAME_PAYLOAD_BYTES)
 *   4      2     seq: frame counter, +1 per frame sent, wraps (a gap = frames lost)
 *   6      76    payload:
 *                  u32 sample   index of the PWM period these outputs belong to (0 = the first
 *                               step after reset): t_s = sample / pwm_hz
 *                  i16 id, iq   then i32 tm, wm, ww, dwm, tw, tas, fx, fzf, fzr, ax, vx, and
 *                  u32 status,  then i32 mass, grade, fbrake, flux, magnet
 *                               = obs_output_t, field by field, in its formats (README "Signals")
 *   82     4     CRC-32 (crc32_ieee, firmware/crc32.h) of bytes 2..81 (version to payload end)
 * Every multi-byte field is little-endian. 86 bytes in all: about 1070 frames/s at 921600 baud.
 * The host decoder is build/host/decode (host_sim/tools/decode.c). */
#ifndef FRAME_H
#define FRAME_H

#include <stdint.h>
#include "observer.h"

#define FRAME_SYNC0 0xA5u
#define FRAME_SYNC1 0x5Au
#define FRAME_VERSION 3u   /* 3: flux and magnet (issue 22) */
#define FRAME_HEADER_BYTES 6u
#define FRAME_PAYLOAD_BYTES 76u
#define FRAME_CRC_BYTES 4u
#define FRAME_BYTES (FRAME_HEADER_BYTES + FRAME_PAYLOAD_BYTES + FRAME_CRC_BYTES)

/* Write one frame into buf; returns FRAME_BYTES. */
uint32_t frame_encode(uint8_t *buf, uint16_t seq, uint32_t sample, const obs_output_t *o);

typedef enum {
    FRAME_OK = 0,
    FRAME_BAD_SYNC,      /* buf does not start with the sync bytes */
    FRAME_BAD_HEADER,    /* unknown version or payload length */
    FRAME_BAD_CRC        /* damaged (or a sync pattern inside another frame's data) */
} frame_status_t;

/* Check and unpack FRAME_BYTES bytes at buf. */
frame_status_t frame_decode(const uint8_t *buf, uint16_t *seq, uint32_t *sample, obs_output_t *o);

#endif
