/* Telemetry from the background loop: the latest published observer outputs, read tear-free
 * from a snapshot (firmware/snapshot.h), sent as one frame (frame.h) through
 * hal_telemetry_write(). A frame is sent only for a publication not sent before, so a fast
 * loop does not repeat itself and a slow link simply skips samples (the frame's sample
 * index says which one it carries). */
#ifndef TELEMETRY_H
#define TELEMETRY_H

#include <stdint.h>
#include "snapshot.h"

typedef struct {
    uint32_t frames;       /* frames sent; the frame's seq is its low 16 bits */
    uint32_t sent;         /* publication count (snapshot_read's count) of the last frame sent */
    uint32_t gave_up;      /* snapshot reads interrupted SNAPSHOT_READ_TRIES times in a row */
} telemetry_t;

void telemetry_init(telemetry_t *t);

/* Send a frame if there is a publication newer than the last one sent. 1 = sent, 0 = not. */
int telemetry_poll(telemetry_t *t, const snapshot_t *s);

#endif
