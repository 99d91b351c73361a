/* Telemetry from the background loop: the latest published observer outputs, read tear-free
 * from a snapshot (firmware/snapshot.h), sent as one frame (frame.h) through
 * hal_telemetry_write(). A frame is sent only for a publication not sent before, so a fast
 * loop does not repeat itself and a slow link simply skips samples (the frame's sample
 * index says which one it carries).
 *
 * The PWM task's hook publishes one sample in TELEMETRY_DECIM, sample TELEMETRY_PHASE of each
 * group (telemetry_due): a frame takes longer than that on any link the boards have (86 bytes,
 * 0.93 ms at 921 600 baud, against 1 ms per 20 samples at 20 kHz), so nothing is lost, and the
 * copy of the outputs (about 25 instructions) leaves the other samples. The phase keeps it off
 * the samples that have other work: a block's last (19, its close) and a CAN cycle's (0 modulo
 * its period, a multiple of 20 at the default rates). */
#ifndef TELEMETRY_H
#define TELEMETRY_H

#include <stdint.h>
#include "snapshot.h"

typedef struct {
    uint32_t frames;       /* frames sent; the frame's seq is its low 16 bits */
    uint32_t sent;         /* publication count (snapshot_read's count) of the last frame sent */
    uint32_t gave_up;      /* snapshot reads interrupted SNAPSHOT_READ_TRIES times in a row */
} telemetry_t;

#define TELEMETRY_DECIM 20u
#define TELEMETRY_PHASE 10u

void telemetry_init(telemetry_t *t);

/* The hook's test, once per sample with a countdown telemetry_init_due() started: 1 when this
 * sample is to be published (samples TELEMETRY_PHASE, + TELEMETRY_DECIM, ...), else 0. */
static inline int telemetry_due(uint32_t *countdown)
{
    int due = 0;
    if (*countdown == 0u) {
        *countdown = TELEMETRY_DECIM - 1u;
        due = 1;
    } else {
        --*countdown;
    }
    return due;
}
static inline uint32_t telemetry_init_due(void)
{
    return TELEMETRY_PHASE;
}

/* Send a frame if there is a publication newer than the last one sent. 1 = sent, 0 = not. */
int telemetry_poll(telemetry_t *t, const snapshot_t *s);

#endif
